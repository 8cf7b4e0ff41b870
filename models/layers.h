#pragma once
// Building blocks of the demo-attention networks (paper Fig. 3, 9, 10).

#include <torch/torch.h>

#include <string>
#include <vector>

namespace itorl::models {

/// A layer with a fused path (models/fused_layers.h: a few BLAS passes, one autograd node each)
/// beside torch's operator-by-operator path. Off by default; both compute the same function.
class Fusable {
 public:
  virtual ~Fusable() = default;
  void set_fused(bool on) { fused_ = on; }
  bool fused() const { return fused_; }

 protected:
  bool fused_ = false;
};

/// Turns the fused path of every Fusable layer under `root` (itself included) on or off; the
/// DA networks call it with their options' `fused`. Returns how many layers it set.
int use_fused_layers(torch::nn::Module& root, bool on);

/// The encoder block of paper Fig. 10, applied token by token: x = LN(x + Dropout(FF(x))).
/// Token-wise (no self-attention), so an expert state and a visited state pass through the same
/// function and stay comparable by dot product.
class FeedForwardBlockImpl : public torch::nn::Module, public Fusable {
 public:
  FeedForwardBlockImpl(int64_t dim, int64_t hidden, double dropout);
  torch::Tensor forward(const torch::Tensor& x);  // (..., dim) → (..., dim)
  /// Acting (fused::rows, evaluation): x (rows, dim) → y (rows, dim), y not aliasing x.
  void forward_rows(const float* x, int64_t rows, float* y);

 private:
  torch::nn::Linear fc1_{nullptr}, fc2_{nullptr};
  torch::nn::LayerNorm norm_{nullptr};
  torch::nn::Dropout dropout_{nullptr};
};
TORCH_MODULE(FeedForwardBlock);

/// A stack of `layers` FeedForwardBlocks after a linear embedding with LeakyReLU.
class TokenEncoderImpl : public torch::nn::Module, public Fusable {
 public:
  TokenEncoderImpl(int64_t in, int64_t dim, int64_t hidden, int64_t layers, double dropout);
  torch::Tensor forward(const torch::Tensor& x);  // (..., in) → (..., dim)
  /// Acting (fused::rows, evaluation): x (rows, in) → y (rows, dim), y not aliasing x.
  void forward_rows(const float* x, int64_t rows, float* y);
  int64_t dim() const { return embed_->weight.size(0); }

 private:
  torch::nn::Linear embed_{nullptr};
  torch::nn::ModuleList blocks_;
};
TORCH_MODULE(TokenEncoder);

/// A critic's output: ω (D, W) embedded with LeakyReLU (W = 0: a constant input), joined to every
/// sample's features, then an MLP to one value. Paper Fig. 9: ω joins before the output MLP.
class TaskHeadImpl : public torch::nn::Module, public Fusable {
 public:
  TaskHeadImpl(int64_t task_dim, int64_t features, int64_t task_embed, int64_t hidden);
  /// (D, W) → (D, task_embed), once per demo.
  torch::Tensor embed_task(const torch::Tensor& task_param);
  /// features (D, n, features), embedded task (D, task_embed) → (D, n).
  torch::Tensor forward(const torch::Tensor& features, const torch::Tensor& task);

 private:
  torch::nn::Linear task_embed_{nullptr}, out1_{nullptr}, out2_{nullptr};
};
TORCH_MODULE(TaskHead);

/// ω as a network input: (D, W), or a (D, 1) zero column when the task has no parameter (W = 0).
torch::Tensor task_input(const torch::Tensor& task_param);

/// The additive attention mask of padded demo steps: (D, T) bool → (D, 1, 1, T), -1e9 where padded.
torch::Tensor attention_bias(const torch::Tensor& padding);

/// One cross-attention layer: the query (grouped samples) attends to a demo's keys and values,
/// then add & norm and a feed-forward block. Keys and values are projected once per demo
/// (project_keys / project_values), the query once per sample.
class DemoAttentionLayerImpl : public torch::nn::Module, public Fusable {
 public:
  DemoAttentionLayerImpl(int64_t dim, int64_t heads, int64_t hidden, double dropout);
  /// (D, T, dim) → (D, h, T, hd)
  torch::Tensor project_keys(const torch::Tensor& keys);
  torch::Tensor project_values(const torch::Tensor& values);
  /// query (D, n, dim), keys/values (D, h, T, hd), bias (D, 1, 1, T) from attention_bias() →
  /// (D, n, dim). If `weights` is given it receives the attention (D, h, n, T).
  torch::Tensor forward(const torch::Tensor& query, const torch::Tensor& keys,
                        const torch::Tensor& values, const torch::Tensor& bias,
                        torch::Tensor* weights = nullptr);
  /// Acting (fused::rows, evaluation): query rows x (rows, dim), row i under demo demo[i] of the
  /// projected keys and values → y (rows, dim), y not aliasing x.
  void forward_rows(const float* x, int64_t rows, const int64_t* demo, const torch::Tensor& keys,
                    const torch::Tensor& values, const torch::Tensor& bias, float* y);
  int64_t heads() const { return heads_; }

 private:
  torch::Tensor split_heads(const torch::Tensor& x) const;  // (D, L, dim) → (D, h, L, hd)
  int64_t heads_, head_dim_;
  torch::nn::Linear wq_{nullptr}, wk_{nullptr}, wv_{nullptr}, wo_{nullptr};
  torch::nn::LayerNorm norm_{nullptr};
  torch::nn::Dropout dropout_{nullptr};
  FeedForwardBlock feed_forward_{nullptr};
};
TORCH_MODULE(DemoAttentionLayer);

/// `count` DemoAttentionLayers registered in `owner` as <name>0, <name>1, ...
std::vector<DemoAttentionLayer> attention_layers(torch::nn::Module& owner, const std::string& name,
                                                 int64_t count, int64_t dim, int64_t heads,
                                                 int64_t hidden, double dropout);

}  // namespace itorl::models
