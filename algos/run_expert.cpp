#include "algos/run_expert.h"

#include <torch/torch.h>

#include "algos/policy.h"
#include "algos/policy_file.h"
#include "algos/run_networks.h"
#include "core/error.h"
#include "envs/policy_expert.h"

namespace itorl::algos {
namespace {

class RunExpert : public envs::PolicyExpert {
 public:
  RunExpert(std::shared_ptr<models::Actor> actor, models::ActionBounds bounds, int observation_dim)
      : actor_(std::move(actor)), bounds_(std::move(bounds)), observation_dim_(observation_dim) {
    actor_->eval();
  }
  int observation_dim() const override { return observation_dim_; }
  Eigen::VectorXf act(const Eigen::VectorXf& o) override {
    c10::InferenceMode inference;
    const torch::Tensor obs = torch::from_blob(const_cast<float*>(o.data()), {1, o.size()}).clone();
    const models::PolicyOutput out = actor_->infer(obs, context_, batch_);
    const torch::Tensor a = models::squash(out.mean, bounds_).contiguous();
    return Eigen::Map<const Eigen::VectorXf>(a.data_ptr<float>(), a.numel());
  }

 private:
  std::shared_ptr<models::Actor> actor_;
  models::ActionBounds bounds_;
  int observation_dim_;
  models::DemoContext context_;  // an expert's actor reads no demo (method sac: mlp)
  models::DemoBatch batch_;
};

}  // namespace

std::unique_ptr<envs::PolicyExpert> load_trained_expert(const envs::PolicyExpertRequest& request) {
  LoadedPolicy p = load_policy(request.folder);
  const std::string& file = p.config_file;
  const nlohmann::json& config = p.config;
  const std::string method = config.value("method", "");
  if (method != request.method)
    throw core::Error(file, "method",
                      "the " + request.suite + " expert is a run of method " + request.method +
                          ", this is " + (method.empty() ? std::string("none") : method));
  const std::string suite =
      config.contains("suite") ? config["suite"].value("name", std::string()) : std::string();
  if (suite != request.suite)
    throw core::Error(file, "suite.name",
                      "the " + request.suite + " expert is a run on " + request.suite +
                          ", this one is on " + suite);
  for (const auto& [section, values] : request.required.items())
    for (const auto& [key, value] : values.items()) {
      const bool has = config.contains(section) && config[section].is_object() &&
                       config[section].contains(key) && config[section][key] == value;
      if (!has) throw core::Error(file, section + "." + key, request.why);
    }
  if (p.observation_dim != request.spec.observation_dim)
    throw core::Error(file, request.field,
                      "the expert acts on " + std::to_string(p.observation_dim) +
                          " observation values, the env's observation has " +
                          std::to_string(request.spec.observation_dim));
  return std::make_unique<RunExpert>(std::move(p.actor), policy_bounds(request.spec, config),
                                     static_cast<int>(p.observation_dim));
}

void install_policy_expert_loader() { envs::set_policy_expert_loader(&algos::load_trained_expert); }

}  // namespace itorl::algos
