#include "models/ensemble_layers.h"

#include <cmath>

#include "core/error.h"
#include "models/attention_kernel.h"
#include "models/fused_layers.h"
#include "models/layers.h"

namespace itorl::models {
namespace F = torch::nn::functional;

namespace {

// (E, ..., dim) shaped view of an (E, dim) parameter, to broadcast over x's middle dimensions.
torch::Tensor per_member(const torch::Tensor& p, const torch::Tensor& x) {
  std::vector<int64_t> shape(static_cast<size_t>(x.dim()), 1);
  shape.front() = p.size(0);
  shape.back() = p.size(1);
  return p.view(shape);
}

}  // namespace

EnsembleLinearImpl::EnsembleLinearImpl(int64_t members, int64_t in, int64_t out) {
  const double bound = 1.0 / std::sqrt(static_cast<double>(in));
  weight_ = register_parameter("weight", torch::empty({members, out, in}).uniform_(-bound, bound));
  bias_ = register_parameter("bias", torch::empty({members, out}).uniform_(-bound, bound));
}

torch::Tensor EnsembleLinearImpl::forward_act(const torch::Tensor& x, bool leaky, bool shared) {
  if (fused_)
    return shared ? fused::linear_shared(x, weight_, bias_, leaky)
                  : fused::linear(x, weight_, bias_, leaky);
  torch::Tensor y;
  if (shared) {
    auto shape = x.sizes().vec();
    shape.insert(shape.begin(), weight_.size(0));
    y = forward(x.unsqueeze(0).expand(shape));
  } else {
    y = forward(x);
  }
  return leaky ? F::leaky_relu(y) : y;
}

torch::Tensor EnsembleLinearImpl::forward(const torch::Tensor& x) {
  if (fused_) return fused::linear(x, weight_, bias_, false);
  const int64_t E = weight_.size(0), out = weight_.size(1), in = weight_.size(2);
  // One baddbmm for all members; x may be a broadcast (stride-0) view of a shared input.
  const torch::Tensor y =
      torch::baddbmm(bias_.unsqueeze(1), x.reshape({E, -1, in}), weight_.transpose(1, 2));
  auto shape = x.sizes().vec();
  shape.back() = out;
  return y.view(shape);
}

EnsembleLayerNormImpl::EnsembleLayerNormImpl(int64_t members, int64_t dim)
    : dim_(dim),
      weight_(register_parameter("weight", torch::ones({members, dim}))),
      bias_(register_parameter("bias", torch::zeros({members, dim}))) {}

torch::Tensor EnsembleLayerNormImpl::forward(const torch::Tensor& x) {
  return torch::addcmul(per_member(bias_, x), torch::layer_norm(x, {dim_}), per_member(weight_, x));
}

EnsembleFeedForwardImpl::EnsembleFeedForwardImpl(int64_t members, int64_t dim, int64_t hidden,
                                                 double dropout)
    : fc1_(register_module("fc1", EnsembleLinear(members, dim, hidden))),
      fc2_(register_module("fc2", EnsembleLinear(members, hidden, dim))),
      norm_(register_module("norm", EnsembleLayerNorm(members, dim))),
      dropout_(register_module("dropout", torch::nn::Dropout(dropout))) {}

torch::Tensor EnsembleFeedForwardImpl::forward(const torch::Tensor& x) {
  if (fused_)
    return fused::residual_norm(x, fc1_->forward_act(x, true), fc2_->weight(), fc2_->bias(),
                                norm_->weight(), norm_->bias(), dropout_->options.p(),
                                is_training());
  return norm_(x + dropout_(fc2_(F::leaky_relu(fc1_(x)))));
}

EnsembleTokenEncoderImpl::EnsembleTokenEncoderImpl(int64_t members, int64_t in, int64_t dim,
                                                   int64_t hidden, int64_t layers, double dropout)
    : members_(members), embed_(register_module("embed", EnsembleLinear(members, in, dim))) {
  for (int64_t i = 0; i < layers; ++i)
    blocks_->push_back(EnsembleFeedForward(members, dim, hidden, dropout));
  register_module("blocks", blocks_);
}

torch::Tensor EnsembleTokenEncoderImpl::forward(const torch::Tensor& x) {
  torch::Tensor h = embed_->forward_act(x, true);
  for (const auto& block : *blocks_) h = block->as<EnsembleFeedForward>()->forward(h);
  return h;
}

torch::Tensor EnsembleTokenEncoderImpl::forward_shared(const torch::Tensor& x) {
  torch::Tensor h = embed_->forward_act(x, true, /*shared=*/true);
  for (const auto& block : *blocks_) h = block->as<EnsembleFeedForward>()->forward(h);
  return h;
}

EnsembleAttentionLayerImpl::EnsembleAttentionLayerImpl(int64_t members, int64_t dim, int64_t heads,
                                                       int64_t hidden, double dropout)
    : heads_(heads), head_dim_(dim / heads) {
  if (heads < 1 || dim % heads != 0)
    throw core::Error("", "heads",
                      "the embedding dimension " + std::to_string(dim) +
                          " must be a multiple of the number of heads " + std::to_string(heads));
  wq_ = register_module("wq", EnsembleLinear(members, dim, dim));
  wk_ = register_module("wk", EnsembleLinear(members, dim, dim));
  wv_ = register_module("wv", EnsembleLinear(members, dim, dim));
  wo_ = register_module("wo", EnsembleLinear(members, dim, dim));
  norm_ = register_module("norm", EnsembleLayerNorm(members, dim));
  dropout_ = register_module("dropout", torch::nn::Dropout(dropout));
  feed_forward_ =
      register_module("feed_forward", EnsembleFeedForward(members, dim, hidden, dropout));
}

torch::Tensor EnsembleAttentionLayerImpl::split_heads(const torch::Tensor& x) const {
  return x.view({x.size(0), x.size(1), x.size(2), heads_, head_dim_}).transpose(2, 3);
}

torch::Tensor EnsembleAttentionLayerImpl::project_keys(const torch::Tensor& keys) {
  return split_heads(wk_(keys));
}

torch::Tensor EnsembleAttentionLayerImpl::project_values(const torch::Tensor& values) {
  return split_heads(wv_(values));
}

torch::Tensor EnsembleAttentionLayerImpl::forward(const torch::Tensor& query,
                                                  const torch::Tensor& keys,
                                                  const torch::Tensor& values,
                                                  const torch::Tensor& bias) {
  const int64_t E = query.size(0), D = query.size(1), n = query.size(2);
  // As DemoAttentionLayer: the scale on the query, one additive padding bias per demo.
  const double scale = 1.0 / std::sqrt(static_cast<double>(head_dim_));
  const torch::Tensor q = split_heads(
      fused_ ? fused::linear(query, wq_->weight(), wq_->bias(), false, scale) : wq_(query) * scale);
  const torch::Tensor attended = attend(q, keys, values, bias)  // (E, D, h, n, hd)
                                     .transpose(2, 3)
                                     .reshape({E, D, n, heads_ * head_dim_});
  if (fused_)
    return feed_forward_(fused::residual_norm(query, attended, wo_->weight(), wo_->bias(),
                                              norm_->weight(), norm_->bias(), dropout_->options.p(),
                                              is_training()));
  return feed_forward_(norm_(query + dropout_(wo_(attended))));
}

EnsembleTaskHeadImpl::EnsembleTaskHeadImpl(int64_t members, int64_t task_dim, int64_t features,
                                           int64_t task_embed, int64_t hidden)
    : members_(members),
      task_embed_(register_module(
          "task_embed", EnsembleLinear(members, std::max<int64_t>(1, task_dim), task_embed))),
      out1_(register_module("out1", EnsembleLinear(members, features + task_embed, hidden))),
      out2_(register_module("out2", EnsembleLinear(members, hidden, 1))) {}

torch::Tensor EnsembleTaskHeadImpl::embed_task(const torch::Tensor& task_param) {
  return task_embed_->forward_act(task_input(task_param), true, /*shared=*/true);
}

torch::Tensor EnsembleTaskHeadImpl::forward(const torch::Tensor& x, const torch::Tensor& task) {
  const torch::Tensor t = task.unsqueeze(2).expand({x.size(0), x.size(1), x.size(2), task.size(2)});
  return out2_->forward_act(out1_->forward_act(torch::cat({x, t}, -1), true), false).squeeze(-1);
}

std::vector<EnsembleAttentionLayer> ensemble_attention_layers(torch::nn::Module& owner,
                                                              const std::string& name,
                                                              int64_t count, int64_t members,
                                                              int64_t dim, int64_t heads,
                                                              int64_t hidden, double dropout) {
  std::vector<EnsembleAttentionLayer> layers;
  for (int64_t i = 0; i < count; ++i)
    layers.push_back(owner.register_module(
        name + std::to_string(i), EnsembleAttentionLayer(members, dim, heads, hidden, dropout)));
  return layers;
}

namespace {

// Calls copy(stacked slice, single tensor) for every parameter of `single`, after checking that
// `stacked` has it with one more leading dimension; then copy_buffer for every buffer.
template <class Copy, class CopyBuffer>
void for_each_member_tensor(const torch::nn::Module& stacked, int64_t i,
                            const torch::nn::Module& single, const Copy& copy,
                            const CopyBuffer& copy_buffer) {
  torch::NoGradGuard no_grad;
  const auto params = stacked.named_parameters(true);
  for (const auto& p : single.named_parameters(true)) {
    const torch::Tensor* s = params.find(p.key());
    if (!s) throw core::Error("", p.key(), "the stacked ensemble has no such parameter");
    if (s->dim() != p.value().dim() + 1 || i < 0 || i >= s->size(0) ||
        s->select(0, i).sizes() != p.value().sizes())
      throw core::Error("", p.key(),
                        "has shape " + c10::str(p.value().sizes()) + " in the single critic, " +
                            c10::str(s->sizes()) + " in the ensemble (member " + std::to_string(i) +
                            ")");
    copy(s->select(0, i), p.value());
  }
  const auto buffers = stacked.named_buffers(true);
  for (const auto& b : single.named_buffers(true)) {
    const torch::Tensor* s = buffers.find(b.key());
    if (!s || s->sizes() != b.value().sizes())
      throw core::Error("", b.key(), "the stacked ensemble has no buffer of this name and shape");
    copy_buffer(*s, b.value());
  }
}

}  // namespace

void load_stacked_member(torch::nn::Module& stacked, int64_t i, const torch::nn::Module& single) {
  for_each_member_tensor(
      stacked, i, single, [](torch::Tensor slice, const torch::Tensor& t) { slice.copy_(t); },
      [](torch::Tensor s, const torch::Tensor& t) { s.copy_(t); });
}

void store_stacked_member(const torch::nn::Module& stacked, int64_t i, torch::nn::Module& single) {
  for_each_member_tensor(
      stacked, i, single, [](const torch::Tensor& slice, torch::Tensor t) { t.copy_(slice); },
      [](const torch::Tensor& s, torch::Tensor t) { t.copy_(s); });
}

}  // namespace itorl::models
