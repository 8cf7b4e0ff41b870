#pragma once
// Stacked building blocks of critic ensembles: E members' weights along a leading dimension, so
// that one batched product (baddbmm, one gemm per member inside torch) serves every member.
//
// Layout: inputs and outputs are (E, ..., features); every parameter is (E, <the single
// layer's shape>), so member i of parameter "x" is the single network's "x" (load_stacked_member).
// The blocks compute what layers.h's single blocks compute, member by member.

#include <torch/torch.h>

#include <string>
#include <vector>

#include "models/layers.h"

namespace itorl::models {

/// E linear layers: (E, ..., in) → (E, ..., out). weight (E, out, in), bias (E, out), drawn as
/// torch::nn::Linear draws them (uniform in ±1/√in).
class EnsembleLinearImpl : public torch::nn::Module, public Fusable {
 public:
  EnsembleLinearImpl(int64_t members, int64_t in, int64_t out);
  torch::Tensor forward(const torch::Tensor& x);
  /// forward(x), then LeakyReLU if `leaky`; `shared`: x (..., in) is every member's input.
  torch::Tensor forward_act(const torch::Tensor& x, bool leaky, bool shared = false);
  const torch::Tensor& weight() const { return weight_; }
  const torch::Tensor& bias() const { return bias_; }

 private:
  torch::Tensor weight_, bias_;
};
TORCH_MODULE(EnsembleLinear);

/// E layer norms over the last dimension (eps 1e-5, as torch::nn::LayerNorm): weight and bias
/// (E, dim).
class EnsembleLayerNormImpl : public torch::nn::Module {
 public:
  EnsembleLayerNormImpl(int64_t members, int64_t dim);
  torch::Tensor forward(const torch::Tensor& x);
  const torch::Tensor& weight() const { return weight_; }
  const torch::Tensor& bias() const { return bias_; }

 private:
  int64_t dim_;
  torch::Tensor weight_, bias_;
};
TORCH_MODULE(EnsembleLayerNorm);

/// FeedForwardBlock ×E: x = LN(x + Dropout(FF(x))).
class EnsembleFeedForwardImpl : public torch::nn::Module, public Fusable {
 public:
  EnsembleFeedForwardImpl(int64_t members, int64_t dim, int64_t hidden, double dropout);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  EnsembleLinear fc1_{nullptr}, fc2_{nullptr};
  EnsembleLayerNorm norm_{nullptr};
  torch::nn::Dropout dropout_{nullptr};
};
TORCH_MODULE(EnsembleFeedForward);

/// TokenEncoder ×E. Its input may be shared by every member: (..., in) without the leading E is
/// broadcast (never copied) to all of them.
class EnsembleTokenEncoderImpl : public torch::nn::Module, public Fusable {
 public:
  EnsembleTokenEncoderImpl(int64_t members, int64_t in, int64_t dim, int64_t hidden, int64_t layers,
                           double dropout);
  /// x (E, ..., in) → (E, ..., dim).
  torch::Tensor forward(const torch::Tensor& x);
  /// The same input for every member: x (..., in) → (E, ..., dim).
  torch::Tensor forward_shared(const torch::Tensor& x);

 private:
  int64_t members_;
  EnsembleLinear embed_{nullptr};
  torch::nn::ModuleList blocks_;
};
TORCH_MODULE(EnsembleTokenEncoder);

/// DemoAttentionLayer ×E. Keys and values are (E, D, h, T, hd); the padding bias of
/// attention_bias(), (D, 1, 1, T), broadcasts over the members.
class EnsembleAttentionLayerImpl : public torch::nn::Module, public Fusable {
 public:
  EnsembleAttentionLayerImpl(int64_t members, int64_t dim, int64_t heads, int64_t hidden,
                             double dropout);
  /// (E, D, T, dim) → (E, D, h, T, hd)
  torch::Tensor project_keys(const torch::Tensor& keys);
  torch::Tensor project_values(const torch::Tensor& values);
  /// query (E, D, n, dim) → (E, D, n, dim).
  torch::Tensor forward(const torch::Tensor& query, const torch::Tensor& keys,
                        const torch::Tensor& values, const torch::Tensor& bias);

 private:
  torch::Tensor split_heads(const torch::Tensor& x) const;  // (E, D, L, dim) → (E, D, h, L, hd)
  int64_t heads_, head_dim_;
  EnsembleLinear wq_{nullptr}, wk_{nullptr}, wv_{nullptr}, wo_{nullptr};
  EnsembleLayerNorm norm_{nullptr};
  torch::nn::Dropout dropout_{nullptr};
  EnsembleFeedForward feed_forward_{nullptr};
};
TORCH_MODULE(EnsembleAttentionLayer);

/// TaskHead ×E: ω (D, W) embedded by every member, joined to its features, an MLP to one value.
class EnsembleTaskHeadImpl : public torch::nn::Module, public Fusable {
 public:
  EnsembleTaskHeadImpl(int64_t members, int64_t task_dim, int64_t features, int64_t task_embed,
                       int64_t hidden);
  /// (D, W) → (E, D, task_embed), once per demo.
  torch::Tensor embed_task(const torch::Tensor& task_param);
  /// features (E, D, n, features), embedded task (E, D, task_embed) → (E, D, n).
  torch::Tensor forward(const torch::Tensor& features, const torch::Tensor& task);

 private:
  int64_t members_;
  EnsembleLinear task_embed_{nullptr}, out1_{nullptr}, out2_{nullptr};
};
TORCH_MODULE(EnsembleTaskHead);

/// `count` EnsembleAttentionLayers registered in `owner` as <name>0, <name>1, ...
std::vector<EnsembleAttentionLayer> ensemble_attention_layers(torch::nn::Module& owner,
                                                              const std::string& name,
                                                              int64_t count, int64_t members,
                                                              int64_t dim, int64_t heads,
                                                              int64_t hidden, double dropout);

/// Member `i` of a stacked module from (to) the single module it stacks: every parameter "x" of
/// the single module is slice i of the stacked "x"; buffers (shared by the members, such as the
/// observation normaliser) are copied as they are. An Error names the first parameter that is
/// missing or has another shape.
void load_stacked_member(torch::nn::Module& stacked, int64_t i, const torch::nn::Module& single);
void store_stacked_member(const torch::nn::Module& stacked, int64_t i, torch::nn::Module& single);

}  // namespace itorl::models
