#include "models/mlp_networks.h"

#include "core/error.h"
#include "models/registry.h"

namespace itorl::models {
namespace {

torch::nn::Sequential relu_mlp(int64_t in, int64_t hidden, int64_t layers, int64_t out) {
  if (hidden < 1 || layers < 1)
    throw core::Error("", "actor.hidden", "an mlp needs at least one layer of at least one unit");
  torch::nn::Sequential seq;
  for (int64_t i = 0; i < layers; ++i) {
    seq->push_back(torch::nn::Linear(i == 0 ? in : hidden, hidden));
    seq->push_back(torch::nn::ReLU());
  }
  seq->push_back(torch::nn::Linear(hidden, out));
  return seq;
}

}  // namespace

MlpActor::MlpActor(const ModelSpec& spec, const MlpOptions& o) : action_dim_(spec.action_dim) {
  normalizer_ = register_module("normalizer", std::make_shared<Normalizer>(spec));
  mlp_ = register_module("mlp",
                         relu_mlp(spec.observation_dim, o.hidden, o.layers, 2 * spec.action_dim));
}

DemoContext MlpActor::encode(const DemoBatch&) { return {}; }

PolicyOutput MlpActor::forward(const torch::Tensor& observations, const DemoContext&,
                               const DemoBatch&, std::vector<torch::Tensor>* attention) {
  if (attention) attention->clear();  // no attention to show
  const torch::Tensor out = mlp_->forward(normalizer_->forward(observations));
  return {out.narrow(1, 0, action_dim_), out.narrow(1, action_dim_, action_dim_).clamp(-20.0, 2.0)};
}

MlpCritic::MlpCritic(const ModelSpec& spec, const MlpOptions& o) {
  normalizer_ = register_module("normalizer", std::make_shared<Normalizer>(spec));
  mlp_ = register_module("mlp",
                         relu_mlp(spec.observation_dim + spec.action_dim, o.hidden, o.layers, 1));
}

DemoContext MlpCritic::encode(const DemoBatch&, const torch::Tensor&) { return {}; }

torch::Tensor MlpCritic::forward(const torch::Tensor& observations, const torch::Tensor& actions,
                                 const DemoContext&, const DemoBatch&) {
  return mlp_->forward(torch::cat({normalizer_->forward(observations), actions}, -1)).squeeze(-1);
}

void register_mlp_networks(Registry& registry) {
  // Small already at the defaults (Gymnasium-size SAC); "tiny" a minute's worth.
  const nlohmann::json sizes = {{"tiny", {{"hidden", 64}}}};
  registry.add_actor(
      "mlp",
      [](const ModelSpec& spec, const nlohmann::json& options) -> std::shared_ptr<Actor> {
        return std::make_shared<MlpActor>(spec, options.get<MlpOptions>());
      },
      MlpOptions{}, sizes);
  registry.add_critic(
      "mlp",
      [](const ModelSpec& spec, const nlohmann::json& options) -> std::shared_ptr<Critic> {
        return std::make_shared<MlpCritic>(spec, options.get<MlpOptions>());
      },
      MlpOptions{}, sizes);
}

}  // namespace itorl::models
