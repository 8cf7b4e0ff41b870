#include "algos/run_expert.h"

#include <torch/torch.h>

#include <filesystem>
#include <fstream>

#include "algos/checkpoint.h"
#include "algos/policy.h"
#include "algos/run_networks.h"
#include "core/demo_file.h"
#include "core/error.h"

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

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw core::Error(path, "control.pusher_expert", "cannot read the expert run's config");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw core::Error(path, "", std::string("not a run config: ") + e.what());
  }
}

}  // namespace

std::unique_ptr<envs::ControlExpert> load_run_expert(envs::ControlKind kind,
                                                     const std::string& run) {
  const std::string config_file = run + "/config.json";
  const nlohmann::json config = read_json(config_file);
  const std::string want = std::string("control/") + envs::control_kind_name(kind);
  const std::string method = config.value("method", "");
  if (method != "sac")
    throw core::Error(config_file, "method",
                      "an expert run is of method sac (plain SAC, the goal revealed), this is " +
                          (method.empty() ? std::string("none") : method));
  const std::string suite = config.at("suite").value("name", "");
  if (suite != want)
    throw core::Error(config_file, "suite.name",
                      "the " + want + " expert is a run on " + want + ", this one is on " + suite);
  if (!config.at("control").value("reveal_goal", false))
    throw core::Error(config_file, "control.reveal_goal",
                      "an expert sees the goal: the run must have control.reveal_goal true");
  const core::DemoSet demos = core::read_demo_file(run + "/demos.h5");
  std::shared_ptr<models::Actor> actor = make_run_actor(config, demos);
  load_actor(run + "/checkpoints/latest.pt", *actor);
  envs::ControlOptions revealed;
  revealed.reveal_goal = true;
  return std::make_unique<RunExpert>(std::move(actor),
                                     action_bounds(envs::control_spec(kind, revealed, want)),
                                     demos.spec.observation_dim);
}

void install_control_expert_loader() {
  envs::set_control_expert_loader(
      [](envs::ControlKind kind, const std::string& path) -> std::unique_ptr<envs::ControlExpert> {
        if (path.empty()) return nullptr;  // the suite names the missing key
        return load_run_expert(kind, path);
      });
}

}  // namespace itorl::algos
