// "mean_pool": the simplest demo-conditioned networks. The demo's (state, action) tokens are
// embedded and averaged into one vector; an MLP acts on (state, that vector). The critic does
// the same with (state, actor's action, expert action) tokens and scores (state, action, vector,
// ω). A template for your own architecture: implement models::Actor / models::Critic, give
// the options JSON conversions, register both by name.

#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include "models/registry.h"

namespace {
using namespace itorl;

struct MeanPoolOptions {
  int64_t embed = 64;
  int64_t hidden = 128;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(MeanPoolOptions, embed, hidden)

// Mean of the embedded tokens over each demo's real (unpadded) steps: (D, T, ·) → (D, embed).
torch::Tensor pool(torch::nn::Linear& embed, const torch::Tensor& tokens,
                   const torch::Tensor& padding) {
  const torch::Tensor keep = (~padding).unsqueeze(-1).to(torch::kFloat32);  // (D, T, 1)
  const torch::Tensor e = torch::relu(embed(tokens)) * keep;
  return e.sum(1) / keep.sum(1).clamp_min(1.0);
}

class MeanPoolActor : public models::Actor {
 public:
  MeanPoolActor(const models::ModelSpec& spec, const MeanPoolOptions& o)
      : action_dim_(spec.action_dim) {
    embed_ = register_module("embed",
                             torch::nn::Linear(spec.observation_dim + spec.action_dim, o.embed));
    fc1_ = register_module("fc1", torch::nn::Linear(spec.observation_dim + o.embed, o.hidden));
    fc2_ = register_module("fc2", torch::nn::Linear(o.hidden, 2 * spec.action_dim));
  }
  models::DemoContext encode(const models::DemoBatch& demos) override {
    models::DemoContext c;
    c.padding = demos.padding;
    c.extra.push_back(pool(embed_, torch::cat({demos.states, demos.actions}, -1), demos.padding));
    return c;
  }
  models::PolicyOutput forward(const torch::Tensor& observations, const models::DemoContext& c,
                               const models::DemoBatch& demos,
                               std::vector<torch::Tensor>* /*attention*/) override {
    const torch::Tensor s = demos.group(observations);  // (D, n, S): samples by demo
    const torch::Tensor ctx = c.extra[0].unsqueeze(1).expand({s.size(0), s.size(1), -1});
    const torch::Tensor out =
        demos.ungroup(fc2_(torch::relu(fc1_(torch::cat({s, ctx}, -1)))));  // (B, 2A)
    return {out.narrow(1, 0, action_dim_),
            out.narrow(1, action_dim_, action_dim_).clamp(-20.0, 2.0)};
  }

 private:
  torch::nn::Linear embed_{nullptr}, fc1_{nullptr}, fc2_{nullptr};
  int64_t action_dim_;
};

class MeanPoolCritic : public models::Critic {
 public:
  MeanPoolCritic(const models::ModelSpec& spec, const MeanPoolOptions& o) {
    const int64_t S = spec.observation_dim, A = spec.action_dim,
                  W = std::max<int64_t>(1, spec.task_param_dim);
    embed_ = register_module("embed", torch::nn::Linear(S + 2 * A, o.embed));
    fc1_ = register_module("fc1", torch::nn::Linear(S + A + o.embed + W, o.hidden));
    fc2_ = register_module("fc2", torch::nn::Linear(o.hidden, 1));
  }
  models::DemoContext encode(const models::DemoBatch& demos,
                             const torch::Tensor& policy_actions) override {
    models::DemoContext c;
    c.padding = demos.padding;
    c.extra.push_back(
        pool(embed_, torch::cat({demos.states, policy_actions, demos.actions}, -1), demos.padding));
    c.task = demos.task_param.size(1) ? demos.task_param : torch::zeros({demos.demos(), 1});
    return c;
  }
  torch::Tensor forward(const torch::Tensor& observations, const torch::Tensor& actions,
                        const models::DemoContext& c, const models::DemoBatch& demos) override {
    const torch::Tensor s = demos.group(observations), a = demos.group(actions);
    const torch::Tensor ctx =
        torch::cat({c.extra[0], c.task}, -1).unsqueeze(1).expand({s.size(0), s.size(1), -1});
    return demos.ungroup(fc2_(torch::relu(fc1_(torch::cat({s, a, ctx}, -1))))).squeeze(-1);
  }

 private:
  torch::nn::Linear embed_{nullptr}, fc1_{nullptr}, fc2_{nullptr};
};

// The options at the run-size presets (`suite.preset=tiny` / `small`: each a subset of the
// options; a preset not named keeps the defaults, the full size).
nlohmann::json sizes() { return {{"tiny", {{"embed", 16}, {"hidden", 32}}}}; }

}  // namespace

ITORL_REGISTER_ACTOR_WITH_SIZES("mean_pool", MeanPoolActor, MeanPoolOptions, sizes());
ITORL_REGISTER_CRITIC_WITH_SIZES("mean_pool", MeanPoolCritic, MeanPoolOptions, sizes());
