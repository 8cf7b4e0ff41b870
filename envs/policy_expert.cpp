#include "envs/policy_expert.h"

#include <mutex>

#include "core/error.h"

namespace itorl::envs {
namespace {

std::mutex loader_mutex;
PolicyExpertLoader& loader() {
  static PolicyExpertLoader l;
  return l;
}

}  // namespace

void set_policy_expert_loader(PolicyExpertLoader l) {
  std::lock_guard<std::mutex> lock(loader_mutex);
  loader() = std::move(l);
}

std::unique_ptr<PolicyExpert> load_policy_expert(const PolicyExpertRequest& request) {
  PolicyExpertLoader l;
  {
    std::lock_guard<std::mutex> lock(loader_mutex);
    l = loader();
  }
  if (!l)
    throw core::Error("", request.field,
                      request.suite +
                          " records its demos with a trained policy, which the learning layer "
                          "loads: no loader is installed (the run layer installs one, "
                          "experiment::wire_services, which the itorl command line and train_run "
                          "call; or algos::install_policy_expert_loader)");
  auto expert = l(request);
  if (!expert) throw core::Error(request.folder, request.field, "no expert was loaded");
  if (expert->observation_dim() != request.spec.observation_dim)
    throw core::Error(request.folder, request.field,
                      "the policy acts on " + std::to_string(expert->observation_dim()) +
                          " observation values, " + request.suite + "'s expert on " +
                          std::to_string(request.spec.observation_dim));
  return expert;
}

}  // namespace itorl::envs
