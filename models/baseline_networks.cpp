#include "models/baseline_networks.h"

#include <cmath>

#include "core/error.h"
#include "models/registry.h"

namespace itorl::models {
namespace F = torch::nn::functional;

namespace {

// Sinusoidal positions (Vaswani et al.) for T demo steps: (T, d), no parameters.
torch::Tensor positions(int64_t T, int64_t d) {
  const torch::Tensor t = torch::arange(T, torch::kFloat32).unsqueeze(1);
  const torch::Tensor i = torch::arange(0, d, 2, torch::kFloat32);
  const torch::Tensor angle = t * torch::exp(i * (-std::log(10000.0) / static_cast<double>(d)));
  torch::Tensor pe = torch::zeros({T, d});
  pe.index_put_({torch::indexing::Slice(), torch::indexing::Slice(0, torch::indexing::None, 2)},
                torch::sin(angle));
  pe.index_put_({torch::indexing::Slice(), torch::indexing::Slice(1, torch::indexing::None, 2)},
                torch::cos(angle).narrow(1, 0, d / 2));
  return pe;
}

std::vector<DemoAttentionLayer> layers(torch::nn::Module& m, const std::string& name, int64_t count,
                                       const TransformerOptions& o) {
  return attention_layers(m, name, count, o.embed, o.heads, o.feed_forward, o.dropout);
}

// Self-attention over each demo's tokens (D, T, d): every token attends to the demo's others.
torch::Tensor self_attend(std::vector<DemoAttentionLayer>& layers, torch::Tensor x,
                          const torch::Tensor& bias) {
  for (auto& layer : layers)
    x = layer->forward(x, layer->project_keys(x), layer->project_values(x), bias);
  return x;
}

torch::nn::Sequential mlp(int64_t in, int64_t hidden, int64_t layers, int64_t out) {
  torch::nn::Sequential seq;
  for (int64_t i = 0; i < layers; ++i) {
    seq->push_back(torch::nn::Linear(i == 0 ? in : hidden, hidden));
    seq->push_back(torch::nn::LeakyReLU());
  }
  seq->push_back(torch::nn::Linear(layers > 0 ? hidden : in, out));
  return seq;
}

// The GRU's last hidden state at each demo's last step: (D, T, ·) tokens → (D, H).
torch::Tensor summarise(torch::nn::GRU& gru, const torch::Tensor& tokens,
                        const torch::Tensor& padding) {
  const torch::Tensor out = std::get<0>(gru->forward(tokens));      // (D, T, H)
  const torch::Tensor last = ((~padding).sum(1) - 1).clamp_min(0);  // (D)
  return out.gather(1, last.view({-1, 1, 1}).expand({out.size(0), 1, out.size(2)})).squeeze(1);
}

}  // namespace

// --- Transformer ------------------------------------------------------------------------------

TransformerActor::TransformerActor(const ModelSpec& spec, const TransformerOptions& o)
    : action_dim_(spec.action_dim) {
  normalizer_ = register_module("normalizer", std::make_shared<Normalizer>(spec));
  token_embed_ = register_module(
      "token_embed", torch::nn::Linear(spec.observation_dim + spec.action_dim, o.embed));
  query_embed_ = register_module("query_embed", torch::nn::Linear(spec.observation_dim, o.embed));
  encoder_ = layers(*this, "encoder", o.encoder_layers, o);
  decoder_ = layers(*this, "decoder", o.decoder_layers, o);
  head_ = register_module("head", torch::nn::Linear(o.embed, 2 * spec.action_dim));
}

DemoContext TransformerActor::encode(const DemoBatch& demos) {
  DemoContext c;
  c.padding = demos.padding;
  c.bias = attention_bias(demos.padding);
  torch::Tensor x =
      token_embed_(torch::cat({normalizer_->forward(demos.states), demos.actions}, -1));
  x = self_attend(encoder_, x + positions(x.size(1), x.size(2)), c.bias);
  for (auto& layer : decoder_) {
    c.keys.push_back(layer->project_keys(x));
    c.values.push_back(layer->project_values(x));
  }
  return c;
}

PolicyOutput TransformerActor::forward(const torch::Tensor& observations, const DemoContext& c,
                                       const DemoBatch& demos,
                                       std::vector<torch::Tensor>* attention) {
  torch::Tensor x = F::leaky_relu(query_embed_(normalizer_->forward(demos.group(observations))));
  for (size_t l = 0; l < decoder_.size(); ++l) {
    torch::Tensor w;
    x = decoder_[l]->forward(x, c.keys[l], c.values[l], c.bias, attention ? &w : nullptr);
    if (attention) attention->push_back(demos.ungroup(w.mean(1)));
  }
  const torch::Tensor out = demos.ungroup(head_(x));
  return {out.narrow(1, 0, action_dim_), out.narrow(1, action_dim_, action_dim_).clamp(-20.0, 2.0)};
}

TransformerCritic::TransformerCritic(const ModelSpec& spec, const TransformerOptions& o) {
  const int64_t S = spec.observation_dim, A = spec.action_dim;
  normalizer_ = register_module("normalizer", std::make_shared<Normalizer>(spec));
  token_embed_ = register_module("token_embed", torch::nn::Linear(S + 2 * A, o.embed));
  query_embed_ = register_module("query_embed", torch::nn::Linear(S + A, o.embed));
  encoder_ = layers(*this, "encoder", o.encoder_layers, o);
  decoder_ = layers(*this, "decoder", o.decoder_layers, o);
  head_ = register_module("head", TaskHead(spec.task_param_dim, o.embed, o.task_embed, o.hidden));
}

DemoContext TransformerCritic::encode(const DemoBatch& demos, const torch::Tensor& policy_actions) {
  DemoContext c;
  c.padding = demos.padding;
  c.bias = attention_bias(demos.padding);
  torch::Tensor x = token_embed_(
      torch::cat({normalizer_->forward(demos.states), policy_actions, demos.actions}, -1));
  x = self_attend(encoder_, x + positions(x.size(1), x.size(2)), c.bias);
  for (auto& layer : decoder_) {
    c.keys.push_back(layer->project_keys(x));
    c.values.push_back(layer->project_values(x));
  }
  c.task = head_->embed_task(demos.task_param);
  return c;
}

torch::Tensor TransformerCritic::forward(const torch::Tensor& observations,
                                         const torch::Tensor& actions, const DemoContext& c,
                                         const DemoBatch& demos) {
  torch::Tensor x = F::leaky_relu(query_embed_(
      torch::cat({normalizer_->forward(demos.group(observations)), demos.group(actions)}, -1)));
  for (size_t l = 0; l < decoder_.size(); ++l)
    x = decoder_[l]->forward(x, c.keys[l], c.values[l], c.bias);
  return demos.ungroup(head_(x, c.task));
}

// --- GRU (CbMRL) ------------------------------------------------------------------------------

namespace {
// torch's GRU with no layer dereferences a missing one (a segfault, not an error).
const GruOptions& checked(const GruOptions& o) {
  if (o.layers < 1) throw core::Error("", "layers", "a GRU needs at least one layer, got 0");
  return o;
}
}  // namespace

GruActor::GruActor(const ModelSpec& spec, const GruOptions& options)
    : action_dim_(spec.action_dim) {
  const GruOptions& o = checked(options);
  normalizer_ = register_module("normalizer", std::make_shared<Normalizer>(spec));
  embed_ =
      register_module("embed", torch::nn::Linear(spec.observation_dim + spec.action_dim, o.embed));
  gru_ = register_module(
      "gru", torch::nn::GRU(
                 torch::nn::GRUOptions(o.embed, o.hidden).num_layers(o.layers).batch_first(true)));
  mlp_ = register_module(
      "mlp", mlp(spec.observation_dim + o.hidden, o.mlp, o.mlp_layers, 2 * spec.action_dim));
}

DemoContext GruActor::encode(const DemoBatch& demos) {
  DemoContext c;
  c.padding = demos.padding;
  const torch::Tensor tokens =
      F::leaky_relu(embed_(torch::cat({normalizer_->forward(demos.states), demos.actions}, -1)));
  c.extra.push_back(summarise(gru_, tokens, demos.padding));  // (D, H)
  return c;
}

PolicyOutput GruActor::forward(const torch::Tensor& observations, const DemoContext& c,
                               const DemoBatch& demos, std::vector<torch::Tensor>* attention) {
  if (attention) attention->clear();                                        // no attention to show
  const torch::Tensor s = normalizer_->forward(demos.group(observations));  // (D, n, S)
  const torch::Tensor context = c.extra.at(0).unsqueeze(1).expand({s.size(0), s.size(1), -1});
  const torch::Tensor out = demos.ungroup(mlp_->forward(torch::cat({s, context}, -1)));
  return {out.narrow(1, 0, action_dim_), out.narrow(1, action_dim_, action_dim_).clamp(-20.0, 2.0)};
}

GruCritic::GruCritic(const ModelSpec& spec, const GruOptions& options) {
  const GruOptions& o = checked(options);
  const int64_t S = spec.observation_dim, A = spec.action_dim;
  normalizer_ = register_module("normalizer", std::make_shared<Normalizer>(spec));
  embed_ = register_module("embed", torch::nn::Linear(S + 2 * A, o.embed));
  gru_ = register_module(
      "gru", torch::nn::GRU(
                 torch::nn::GRUOptions(o.embed, o.hidden).num_layers(o.layers).batch_first(true)));
  task_embed_ = register_module(
      "task_embed", torch::nn::Linear(std::max<int64_t>(1, spec.task_param_dim), o.task_embed));
  mlp_ = register_module("mlp", mlp(S + A + o.hidden + o.task_embed, o.mlp, o.mlp_layers, 1));
}

DemoContext GruCritic::encode(const DemoBatch& demos, const torch::Tensor& policy_actions) {
  DemoContext c;
  c.padding = demos.padding;
  const torch::Tensor tokens = F::leaky_relu(
      embed_(torch::cat({normalizer_->forward(demos.states), policy_actions, demos.actions}, -1)));
  c.extra.push_back(summarise(gru_, tokens, demos.padding));
  c.task = F::leaky_relu(task_embed_(task_input(demos.task_param)));
  return c;
}

torch::Tensor GruCritic::forward(const torch::Tensor& observations, const torch::Tensor& actions,
                                 const DemoContext& c, const DemoBatch& demos) {
  const torch::Tensor s = normalizer_->forward(demos.group(observations));
  const auto D = s.size(0), n = s.size(1);
  const torch::Tensor context =
      torch::cat({c.extra.at(0), c.task}, -1).unsqueeze(1).expand({D, n, -1});
  const torch::Tensor q = mlp_->forward(torch::cat({s, demos.group(actions), context}, -1));
  return demos.ungroup(q).squeeze(-1);
}

void register_baseline_networks(Registry& registry) {
  // The actors' schemas leave out the critic-only keys. The critics' defaults are larger, to
  // match the DA critic's parameter count (its three token encoders) within 10 %.
  nlohmann::json transformer_actor = TransformerOptions{}, gru_actor = GruOptions{};
  transformer_actor.erase("task_embed");
  transformer_actor.erase("hidden");
  gru_actor.erase("task_embed");
  TransformerOptions transformer_critic;
  transformer_critic.encoder_layers = 5;
  transformer_critic.decoder_layers = 5;
  transformer_critic.hidden = 512;
  GruOptions gru_critic;
  gru_critic.mlp_layers = 3;
  // The run sizes: at "small" manip_small's networks of the DA networks' budget (within 10 %),
  // at "tiny" the same shapes at width 32; the defaults are the paper's.
  const nlohmann::json transformer_small = {{"embed", 64},         {"heads", 4},
                                            {"encoder_layers", 2}, {"decoder_layers", 3},
                                            {"feed_forward", 128}, {"dropout", 0.0}};
  const nlohmann::json transformer_tiny = {{"embed", 32},         {"heads", 2},
                                           {"encoder_layers", 1}, {"decoder_layers", 1},
                                           {"feed_forward", 64},  {"dropout", 0.0}};
  nlohmann::json transformer_critic_tiny = transformer_tiny;
  transformer_critic_tiny["hidden"] = 64;
  const nlohmann::json gru_small = {
      {"embed", 64}, {"hidden", 112}, {"layers", 2}, {"mlp", 128}, {"mlp_layers", 2}};
  const nlohmann::json gru_tiny = {
      {"embed", 32}, {"hidden", 32}, {"layers", 1}, {"mlp", 64}, {"mlp_layers", 2}};
  nlohmann::json gru_critic_small = gru_small, gru_critic_tiny = gru_tiny;
  gru_critic_small["mlp_layers"] = 3;  // as the default critic's
  gru_critic_tiny["mlp_layers"] = 3;
  registry.add_actor(
      "transformer",
      [](const ModelSpec& spec, const nlohmann::json& options) -> std::shared_ptr<Actor> {
        return std::make_shared<TransformerActor>(spec, options.get<TransformerOptions>());
      },
      transformer_actor, {{"small", transformer_small}, {"tiny", transformer_tiny}});
  nlohmann::json transformer_critic_small = transformer_small;
  transformer_critic_small["hidden"] = 256;
  registry.add_critic(
      "transformer",
      [](const ModelSpec& spec, const nlohmann::json& options) -> std::shared_ptr<Critic> {
        return std::make_shared<TransformerCritic>(spec, options.get<TransformerOptions>());
      },
      transformer_critic, {{"small", transformer_critic_small}, {"tiny", transformer_critic_tiny}});
  registry.add_actor(
      "gru",
      [](const ModelSpec& spec, const nlohmann::json& options) -> std::shared_ptr<Actor> {
        return std::make_shared<GruActor>(spec, options.get<GruOptions>());
      },
      gru_actor, {{"small", gru_small}, {"tiny", gru_tiny}});
  registry.add_critic(
      "gru",
      [](const ModelSpec& spec, const nlohmann::json& options) -> std::shared_ptr<Critic> {
        return std::make_shared<GruCritic>(spec, options.get<GruOptions>());
      },
      gru_critic, {{"small", gru_critic_small}, {"tiny", gru_critic_tiny}});
}

}  // namespace itorl::models
