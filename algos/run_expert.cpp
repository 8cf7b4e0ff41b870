#include "algos/run_expert.h"

#include <torch/torch.h>

#include "algos/policy.h"
#include "algos/policy_file.h"
#include "algos/run_networks.h"
#include "core/data_files.h"
#include "core/error.h"
#include "envs/control/control_suite.h"

namespace itorl::algos {
namespace {

class RunExpert : public envs::ControlExpert {
 public:
  RunExpert(std::shared_ptr<models::Actor> actor, models::ActionBounds bounds, int observation_dim)
      : actor_(std::move(actor)), bounds_(std::move(bounds)), observation_dim_(observation_dim) {
    actor_->eval();
  }
  Eigen::VectorXf act(const envs::ControlEnv& env) override {
    const Eigen::VectorXf o = env.revealed_observation();
    if (o.size() != observation_dim_)
      throw core::Error("", "control.pusher_expert",
                        "the expert acts on " + std::to_string(observation_dim_) +
                            " observation values, the env gives " + std::to_string(o.size()));
    c10::InferenceMode inference;
    const torch::Tensor obs = torch::from_blob(const_cast<float*>(o.data()), {1, o.size()}).clone();
    const models::PolicyOutput out = actor_->forward(obs, context_, batch_);
    const torch::Tensor a = models::squash(out.mean, bounds_).contiguous();
    return Eigen::Map<const Eigen::VectorXf>(a.data_ptr<float>(), a.numel());
  }

 private:
  std::shared_ptr<models::Actor> actor_;
  models::ActionBounds bounds_;
  int observation_dim_;
  models::DemoContext context_;  // an mlp actor reads no demo
  models::DemoBatch batch_;
};

}  // namespace

std::string shipped_expert(envs::ControlKind kind) {
  return core::data_file(std::string("experts/control_") + envs::control_kind_name(kind),
                         "control.pusher_expert");
}

std::unique_ptr<envs::ControlExpert> load_run_expert(envs::ControlKind kind,
                                                     const std::string& folder) {
  LoadedPolicy p = load_policy(folder);
  const std::string config_file = p.config_file;
  const nlohmann::json& config = p.config;
  const std::string want = std::string("control/") + envs::control_kind_name(kind);
  const std::string method = config.value("method", "");
  if (method != "sac")
    throw core::Error(config_file, "method",
                      "an expert run is of method sac (plain SAC, the goal revealed), this is " +
                          (method.empty() ? std::string("none") : method));
  const std::string suite =
      config.contains("suite") ? config["suite"].value("name", std::string()) : std::string();
  if (suite != want)
    throw core::Error(config_file, "suite.name",
                      "the " + want + " expert is a run on " + want + ", this one is on " + suite);
  if (!config.contains("control") || !config["control"].value("reveal_goal", false))
    throw core::Error(config_file, "control.reveal_goal",
                      "an expert sees the goal: the run must have control.reveal_goal true");
  envs::ControlOptions revealed;
  revealed.reveal_goal = true;
  return std::make_unique<RunExpert>(
      std::move(p.actor), policy_bounds(envs::control_spec(kind, revealed, want), config),
      static_cast<int>(p.observation_dim));
}

void install_control_expert_loader() {
  envs::set_control_expert_loader(
      [](envs::ControlKind kind, const std::string& path) -> std::unique_ptr<envs::ControlExpert> {
        return load_run_expert(kind, path.empty() ? shipped_expert(kind) : path);
      });
}

}  // namespace itorl::algos
