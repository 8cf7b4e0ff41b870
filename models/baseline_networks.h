#pragma once
// The architectures the paper compares DAAC against (Sec. 5.2, 5.4), registered by name:
//
//   "transformer"  a standard Transformer encoder-decoder over the demo: the demo's
//                  (state, action) pairs are one token each, encoded by self-attention; the
//                  visited state is the decoder's query and attends to the encoded tokens, keys
//                  and values alike (no states-as-keys / actions-as-values split). The actor of
//                  DCRL, TRANS-BC and "DAAC using Transformer"; the critic of DCRL and of
//                  "DAAC using Transformer" (its tokens add the actor's action, as the DA critic).
//   "gru"          CbMRL: a multi-layer GRU reads the demo's (state, action) tokens into one
//                  context vector; an MLP acts on (state, context). The critic reads
//                  (state, actor's action, expert action) tokens and scores (state, action,
//                  context, ω).
//
// Default sizes keep each network within 10 % of the DA network's parameter count at the
// paper's sizes (tests/test_baseline_networks.cpp checks it): at the maze's S = 10, A = 2,
// W = 290 the transformer actor has 1,195,908 parameters (DA 1,194,244), its critic, registered
// with 5 + 5 layers and a 512-unit output MLP, 1,407,793 (DA 1,371,057); the GRU actor 1,222,788,
// its critic (3 MLP layers) 1,297,329.

#include <nlohmann/json.hpp>

#include "models/da_networks.h"

namespace itorl::models {

struct TransformerOptions {
  int64_t embed = 128;
  int64_t heads = 16;
  int64_t encoder_layers = 3;  ///< self-attention layers over the demo tokens
  int64_t decoder_layers = 6;  ///< cross-attention layers of the query
  int64_t feed_forward = 256;
  int64_t task_embed = 16;  ///< critic: ω embedding joined before the output MLP
  int64_t hidden = 256;     ///< critic: output MLP hidden units
  double dropout = 0.1;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(TransformerOptions, embed, heads, encoder_layers,
                                                decoder_layers, feed_forward, task_embed, hidden,
                                                dropout)

struct GruOptions {
  int64_t embed = 128;   ///< token embedding before the GRU
  int64_t hidden = 256;  ///< GRU hidden units (the context vector's size)
  int64_t layers = 3;    ///< GRU layers
  int64_t mlp = 256;     ///< hidden units of the policy / value MLP
  int64_t mlp_layers = 2;
  int64_t task_embed = 16;  ///< critic: ω embedding
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(GruOptions, embed, hidden, layers, mlp, mlp_layers,
                                                task_embed)

/// Self-attention over the demo's tokens, then N cross-attention layers from the query.
class TransformerActor : public Actor {
 public:
  TransformerActor(const ModelSpec& spec, const TransformerOptions& options);
  DemoContext encode(const DemoBatch& demos) override;
  PolicyOutput forward(const torch::Tensor& observations, const DemoContext& context,
                       const DemoBatch& demos,
                       std::vector<torch::Tensor>* attention = nullptr) override;

 private:
  std::shared_ptr<Normalizer> normalizer_;
  torch::nn::Linear token_embed_{nullptr}, query_embed_{nullptr}, head_{nullptr};
  std::vector<DemoAttentionLayer> encoder_, decoder_;
  int64_t action_dim_;
};

class TransformerCritic : public Critic {
 public:
  TransformerCritic(const ModelSpec& spec, const TransformerOptions& options);
  DemoContext encode(const DemoBatch& demos, const torch::Tensor& policy_actions) override;
  torch::Tensor forward(const torch::Tensor& observations, const torch::Tensor& actions,
                        const DemoContext& context, const DemoBatch& demos) override;

 private:
  std::shared_ptr<Normalizer> normalizer_;
  torch::nn::Linear token_embed_{nullptr}, query_embed_{nullptr};
  std::vector<DemoAttentionLayer> encoder_, decoder_;
  TaskHead head_{nullptr};
};

class GruActor : public Actor {
 public:
  GruActor(const ModelSpec& spec, const GruOptions& options);
  DemoContext encode(const DemoBatch& demos) override;
  PolicyOutput forward(const torch::Tensor& observations, const DemoContext& context,
                       const DemoBatch& demos,
                       std::vector<torch::Tensor>* attention = nullptr) override;

 private:
  std::shared_ptr<Normalizer> normalizer_;
  torch::nn::Linear embed_{nullptr};
  torch::nn::GRU gru_{nullptr};
  torch::nn::Sequential mlp_{nullptr};
  int64_t action_dim_;
};

class GruCritic : public Critic {
 public:
  GruCritic(const ModelSpec& spec, const GruOptions& options);
  DemoContext encode(const DemoBatch& demos, const torch::Tensor& policy_actions) override;
  torch::Tensor forward(const torch::Tensor& observations, const torch::Tensor& actions,
                        const DemoContext& context, const DemoBatch& demos) override;

 private:
  std::shared_ptr<Normalizer> normalizer_;
  torch::nn::Linear embed_{nullptr}, task_embed_{nullptr};
  torch::nn::GRU gru_{nullptr};
  torch::nn::Sequential mlp_{nullptr};
};

}  // namespace itorl::models
