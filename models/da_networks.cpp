#include "models/da_networks.h"

#include "core/error.h"
#include "models/fused_layers.h"
#include "models/registry.h"

namespace itorl::models {
namespace F = torch::nn::functional;

Normalizer::Normalizer(const ModelSpec& spec) {
  const auto S = spec.observation_dim;
  torch::Tensor mean = torch::zeros({S}), std = torch::ones({S});
  if (static_cast<int64_t>(spec.observation_mean.size()) == S)
    mean = torch::tensor(spec.observation_mean, torch::kFloat32);
  if (static_cast<int64_t>(spec.observation_std.size()) == S)
    // The floor is the spec's (algos::model_spec, config section normalize); this one only
    // keeps a zero std of a hand-made spec from dividing by zero.
    std = torch::tensor(spec.observation_std, torch::kFloat32).clamp_min(1e-6);
  mean_ = register_buffer("mean", mean);
  inv_std_ = register_buffer("inv_std", 1.0 / std);
}

torch::Tensor Normalizer::forward(const torch::Tensor& observations) const {
  return (observations - mean_) * inv_std_;
}

void Normalizer::forward_rows(const float* x, int64_t rows, float* y) const {
  const int64_t S = mean_.numel();
  const float *mean = mean_.data_ptr<float>(), *inv = inv_std_.data_ptr<float>();
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t j = 0; j < S; ++j) y[r * S + j] = (x[r * S + j] - mean[j]) * inv[j];
}

DaActor::DaActor(const ModelSpec& spec, const DaActorOptions& o)
    : action_dim_(spec.action_dim), state_values_(o.values == "state_action"), fused_(o.fused) {
  if (o.values != "action" && o.values != "state_action")
    throw core::Error("", "values",
                      "expected \"action\" (the demo's actions, the paper's text) or "
                      "\"state_action\" (the demo's states and actions, the public reference), "
                      "got \"" +
                          o.values + "\"");
  normalizer_ = register_module("normalizer", std::make_shared<Normalizer>(spec));
  state_encoder_ = register_module(
      "state_encoder",
      TokenEncoder(spec.observation_dim, o.embed, o.feed_forward, o.encoder_layers, o.dropout));
  // The module keeps its name with either input ("action_encoder"), so that checkpoints of
  // runs from before the option load as they are.
  action_encoder_ = register_module(
      "action_encoder",
      TokenEncoder(state_values_ ? spec.observation_dim + spec.action_dim : spec.action_dim,
                   o.embed, o.feed_forward, o.encoder_layers, o.dropout));
  layers_ =
      attention_layers(*this, "cross", o.cross_layers, o.embed, o.heads, o.feed_forward, o.dropout);
  head_ = register_module("head", torch::nn::Linear(o.embed, 2 * spec.action_dim));
  use_fused_layers(*this, o.fused);
}

DemoContext DaActor::encode(const DemoBatch& demos) {
  DemoContext c;
  const torch::Tensor states = normalizer_->forward(demos.states);  // (D, T, S)
  const torch::Tensor keys = state_encoder_(states);                // (D, T, d)
  const torch::Tensor values = action_encoder_(                     // (D, T, d)
      state_values_ ? torch::cat({states, demos.actions}, -1) : demos.actions);
  for (auto& layer : layers_) {
    c.keys.push_back(layer->project_keys(keys));
    c.values.push_back(layer->project_values(values));
  }
  c.padding = demos.padding;
  c.bias = attention_bias(demos.padding);
  return c;
}

PolicyOutput DaActor::forward(const torch::Tensor& observations, const DemoContext& c,
                              const DemoBatch& demos, std::vector<torch::Tensor>* attention) {
  torch::Tensor x = state_encoder_(normalizer_->forward(demos.group(observations)));  // (D, n, d)
  for (size_t l = 0; l < layers_.size(); ++l) {
    torch::Tensor w;
    x = layers_[l]->forward(x, c.keys[l], c.values[l], c.bias, attention ? &w : nullptr);
    if (attention) attention->push_back(demos.ungroup(w.mean(1)));  // (B, T)
  }
  const torch::Tensor out = demos.ungroup(
      fused_ ? fused::linear(x, head_->weight, head_->bias, false) : head_(x));  // (B, 2A)
  return {out.narrow(1, 0, action_dim_), out.narrow(1, action_dim_, action_dim_).clamp(-20.0, 2.0)};
}

namespace {
constexpr int64_t kInferRows = 64;  // DaActor::infer's raw rows up to this many
}  // namespace

PolicyOutput DaActor::infer(const torch::Tensor& observations, const DemoContext& c,
                            const DemoBatch& demos) {
  // Few rows only: for hundreds (SAC's pass over every demo state) forward()'s products grouped
  // by demo are faster (BM_SacUpdateRecipe 22.9 ms with its 460 rows here, 22.0 there).
  if (!fused_ || is_training() || torch::GradMode::is_enabled() ||
      observations.size(0) > kInferRows)
    return forward(observations, c, demos);
  const torch::Tensor obs = observations.contiguous(), index = demos.index.contiguous();
  // Anything but (B, S) float rows, one demo index each: forward() says what is wrong.
  if (obs.scalar_type() != torch::kFloat || index.scalar_type() != torch::kLong || obs.dim() != 2 ||
      obs.size(1) != normalizer_->dims() || index.numel() != obs.size(0) ||
      c.keys.size() != layers_.size())
    return forward(observations, c, demos);
  const int64_t B = obs.size(0), S = obs.size(1), dim = state_encoder_->dim();
  std::vector<float> normalised(static_cast<size_t>(B * S));
  normalizer_->forward_rows(obs.data_ptr<float>(), B, normalised.data());
  std::vector<float> x(static_cast<size_t>(B * dim)), y(x.size());
  state_encoder_->forward_rows(normalised.data(), B, x.data());
  const int64_t* demo = index.data_ptr<int64_t>();
  for (size_t l = 0; l < layers_.size(); ++l) {
    layers_[l]->forward_rows(x.data(), B, demo, c.keys[l], c.values[l], c.bias, y.data());
    x.swap(y);
  }
  torch::Tensor out = torch::empty({B, 2 * action_dim_});
  fused::rows::linear(x.data(), B, head_->weight, head_->bias, false, 1.0f, out.data_ptr<float>());
  return {out.narrow(1, 0, action_dim_), out.narrow(1, action_dim_, action_dim_).clamp(-20.0, 2.0)};
}

bool reference_layout(const DaCriticOptions& o) {
  if (o.layout != "paper" && o.layout != "reference")
    throw core::Error("", "layout",
                      "expected \"paper\" (Fig. 9: the query encodes the visited state and the "
                      "action) or \"reference\" (the public reference's critic: a shared state "
                      "encoder, self-attention over the values, the action after the attention), "
                      "got \"" +
                          o.layout + "\"");
  return o.layout == "reference";
}

// Layout "reference": the value tokens' encoder is an embedding (no feed-forward blocks), then
// `encoder_layers` self-attention blocks over the demo's steps (as the reference's transformer
// encoder); the query is encoded by the keys' encoder, so no query encoder exists.
DaCritic::DaCritic(const ModelSpec& spec, const DaCriticOptions& o)
    : reference_(reference_layout(o)) {
  const int64_t S = spec.observation_dim, A = spec.action_dim;
  normalizer_ = register_module("normalizer", std::make_shared<Normalizer>(spec));
  key_encoder_ = register_module(
      "key_encoder", TokenEncoder(S, o.embed, o.feed_forward, o.encoder_layers, o.dropout));
  value_encoder_ =
      register_module("value_encoder", TokenEncoder(S + 2 * A, o.embed, o.feed_forward,
                                                    reference_ ? 0 : o.encoder_layers, o.dropout));
  if (reference_)
    value_attention_ = attention_layers(*this, "value_attention", o.encoder_layers, o.embed,
                                        o.heads, o.feed_forward, o.dropout);
  else
    query_encoder_ = register_module(
        "query_encoder", TokenEncoder(S + A, o.embed, o.feed_forward, o.encoder_layers, o.dropout));
  layers_ =
      attention_layers(*this, "cross", o.cross_layers, o.embed, o.heads, o.feed_forward, o.dropout);
  head_ = register_module("head", TaskHead(spec.task_param_dim, o.embed + (reference_ ? A : 0),
                                           o.task_embed, o.hidden));
  use_fused_layers(*this, o.fused);
}

DemoContext DaCritic::encode(const DemoBatch& demos, const torch::Tensor& policy_actions) {
  DemoContext c;
  const torch::Tensor states = normalizer_->forward(demos.states);
  const torch::Tensor keys = key_encoder_(states);
  torch::Tensor values = value_encoder_(torch::cat({states, policy_actions, demos.actions}, -1));
  c.bias = attention_bias(demos.padding);
  for (auto& block : value_attention_)  // layout "reference": the values attend to each other
    values =
        block->forward(values, block->project_keys(values), block->project_values(values), c.bias);
  for (auto& layer : layers_) {
    c.keys.push_back(layer->project_keys(keys));
    c.values.push_back(layer->project_values(values));
  }
  c.padding = demos.padding;
  c.task = head_->embed_task(demos.task_param);  // (D, task_embed)
  return c;
}

torch::Tensor DaCritic::forward(const torch::Tensor& observations, const torch::Tensor& actions,
                                const DemoContext& c, const DemoBatch& demos) {
  const torch::Tensor states = normalizer_->forward(demos.group(observations));
  torch::Tensor x = reference_ ? key_encoder_(states)
                               : query_encoder_(torch::cat({states, demos.group(actions)}, -1));
  for (size_t l = 0; l < layers_.size(); ++l)
    x = layers_[l]->forward(x, c.keys[l], c.values[l], c.bias);
  if (reference_) x = torch::cat({x, demos.group(actions)}, -1);
  return demos.ungroup(head_(x, c.task));
}

DaCriticEnsemble::DaCriticEnsemble(const ModelSpec& spec, const DaCriticOptions& o, int64_t E)
    : spec_(spec), options_(o), members_(E), reference_(reference_layout(o)) {
  if (E < 1) throw core::Error("", "critic", "an ensemble needs at least one member");
  const int64_t S = spec.observation_dim, A = spec.action_dim;
  normalizer_ = register_module("normalizer", std::make_shared<Normalizer>(spec));
  key_encoder_ = register_module("key_encoder", EnsembleTokenEncoder(E, S, o.embed, o.feed_forward,
                                                                     o.encoder_layers, o.dropout));
  value_encoder_ = register_module(
      "value_encoder", EnsembleTokenEncoder(E, S + 2 * A, o.embed, o.feed_forward,
                                            reference_ ? 0 : o.encoder_layers, o.dropout));
  if (reference_)
    value_attention_ = ensemble_attention_layers(*this, "value_attention", o.encoder_layers, E,
                                                 o.embed, o.heads, o.feed_forward, o.dropout);
  else
    query_encoder_ = register_module(
        "query_encoder",
        EnsembleTokenEncoder(E, S + A, o.embed, o.feed_forward, o.encoder_layers, o.dropout));
  layers_ = ensemble_attention_layers(*this, "cross", o.cross_layers, E, o.embed, o.heads,
                                      o.feed_forward, o.dropout);
  head_ = register_module(
      "head", EnsembleTaskHead(E, spec.task_param_dim, o.embed + (reference_ ? A : 0), o.task_embed,
                               o.hidden));
  use_fused_layers(*this, o.fused);
}

DemoContext DaCriticEnsemble::encode(const DemoBatch& demos, const torch::Tensor& policy_actions) {
  DemoContext c;
  const torch::Tensor states = normalizer_->forward(demos.states);  // (D, T, S), shared
  const torch::Tensor keys = key_encoder_->forward_shared(states);  // (E, D, T, d)
  torch::Tensor values =
      value_encoder_->forward_shared(torch::cat({states, policy_actions, demos.actions}, -1));
  c.bias = attention_bias(demos.padding);  // (D, 1, 1, T), broadcast over the members
  for (auto& block : value_attention_)
    values =
        block->forward(values, block->project_keys(values), block->project_values(values), c.bias);
  for (auto& layer : layers_) {
    c.keys.push_back(layer->project_keys(keys));  // (E, D, h, T, hd)
    c.values.push_back(layer->project_values(values));
  }
  c.padding = demos.padding;
  c.task = head_->embed_task(demos.task_param);  // (E, D, task_embed)
  return c;
}

torch::Tensor DaCriticEnsemble::forward(const torch::Tensor& observations,
                                        const torch::Tensor& actions, const DemoContext& c,
                                        const DemoBatch& demos) {
  const torch::Tensor states = normalizer_->forward(demos.group(observations));
  torch::Tensor x =
      reference_ ? key_encoder_->forward_shared(states)
                 : query_encoder_->forward_shared(torch::cat({states, demos.group(actions)}, -1));
  for (size_t l = 0; l < layers_.size(); ++l)
    x = layers_[l]->forward(x, c.keys[l], c.values[l], c.bias);
  if (reference_) {
    const torch::Tensor a = demos.group(actions);  // (D, n, A), every member's
    x = torch::cat({x, a.unsqueeze(0).expand({members_, a.size(0), a.size(1), a.size(2)})}, -1);
  }
  const torch::Tensor q = head_(x, c.task);        // (E, D, n)
  return demos.ungroup(q.permute({1, 2, 0})).t();  // (B, E) → (E, B)
}

std::shared_ptr<Critic> DaCriticEnsemble::make_member() const {
  return std::make_shared<DaCritic>(spec_, options_);
}

void DaCriticEnsemble::load_member(int64_t i, const Critic& from) {
  load_stacked_member(*this, i, from);
}

void DaCriticEnsemble::store_member(int64_t i, Critic& to) const {
  store_stacked_member(*this, i, to);
}

void register_da_networks(Registry& registry) {
  // The run sizes: "small" the studies' reduced networks (about 0.2 M + 0.35 M parameters: the
  // quickstart's and manip_small's), "tiny" a minute's worth; the defaults are the paper's.
  const nlohmann::json small = {
      {"embed", 64}, {"heads", 4}, {"encoder_layers", 2}, {"feed_forward", 128}, {"dropout", 0.0}};
  const nlohmann::json tiny = {{"embed", 32},       {"heads", 2},         {"encoder_layers", 1},
                               {"cross_layers", 1}, {"feed_forward", 64}, {"dropout", 0.0}};
  nlohmann::json actor_small = small, critic_small = small, critic_tiny = tiny;
  actor_small["cross_layers"] = 3;
  critic_small["cross_layers"] = 2;
  critic_tiny["hidden"] = 64;
  registry.add_actor(
      "da",
      [](const ModelSpec& spec, const nlohmann::json& options) -> std::shared_ptr<Actor> {
        return std::make_shared<DaActor>(spec, options.get<DaActorOptions>());
      },
      DaActorOptions{}, {{"small", actor_small}, {"tiny", tiny}});
  registry.add_critic(
      "da",
      [](const ModelSpec& spec, const nlohmann::json& options) -> std::shared_ptr<Critic> {
        return std::make_shared<DaCritic>(spec, options.get<DaCriticOptions>());
      },
      DaCriticOptions{}, {{"small", critic_small}, {"tiny", critic_tiny}});
  registry.add_critic_ensemble("da",
                               [](const ModelSpec& spec, const nlohmann::json& options,
                                  int64_t members) -> std::shared_ptr<CriticEnsemble> {
                                 return std::make_shared<DaCriticEnsemble>(
                                     spec, options.get<DaCriticOptions>(), members);
                               });
}

}  // namespace itorl::models
