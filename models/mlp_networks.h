#pragma once
// "mlp": plain SAC's networks, which ignore the demo. The actor maps the (normalised)
// observation to a Gaussian's mean and log-std through an MLP; the critic maps (observation,
// action) to Q. Method `sac` uses them for what a user checks a framework against (Gymnasium's
// tasks with the goal revealed) and to train experts no script exists for (Pusher).
// Default sizes: 2 hidden layers of 256 ReLU units (Stable-Baselines3's and CleanRL's SAC).

#include <nlohmann/json.hpp>

#include "models/da_networks.h"

namespace itorl::models {

struct MlpOptions {
  int64_t hidden = 256;
  int64_t layers = 2;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(MlpOptions, hidden, layers)

class MlpActor : public Actor {
 public:
  MlpActor(const ModelSpec& spec, const MlpOptions& options);
  /// Nothing: the demo is not read.
  DemoContext encode(const DemoBatch& demos) override;
  PolicyOutput forward(const torch::Tensor& observations, const DemoContext& context,
                       const DemoBatch& demos,
                       std::vector<torch::Tensor>* attention = nullptr) override;

 private:
  std::shared_ptr<Normalizer> normalizer_;
  torch::nn::Sequential mlp_{nullptr};
  int64_t action_dim_;
};

class MlpCritic : public Critic {
 public:
  MlpCritic(const ModelSpec& spec, const MlpOptions& options);
  DemoContext encode(const DemoBatch& demos, const torch::Tensor& policy_actions) override;
  torch::Tensor forward(const torch::Tensor& observations, const torch::Tensor& actions,
                        const DemoContext& context, const DemoBatch& demos) override;

 private:
  std::shared_ptr<Normalizer> normalizer_;
  torch::nn::Sequential mlp_{nullptr};
};

}  // namespace itorl::models
