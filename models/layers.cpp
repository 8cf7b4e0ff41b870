#include "models/layers.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"
#include "models/attention_kernel.h"
#include "models/fused_layers.h"

namespace itorl::models {
namespace F = torch::nn::functional;

int use_fused_layers(torch::nn::Module& root, bool on) {
  // Not modules(include_self = true): the networks call this from their constructors, before
  // any shared_ptr owns them.
  int n = 0;
  const auto set = [&](torch::nn::Module* m) {
    if (auto* f = dynamic_cast<Fusable*>(m)) {
      f->set_fused(on);
      ++n;
    }
  };
  set(&root);
  for (const auto& m : root.modules(/*include_self=*/false)) set(m.get());
  return n;
}

torch::Tensor attention_bias(const torch::Tensor& padding) {
  const int64_t D = padding.size(0), T = padding.size(1);
  return torch::zeros({D, 1, 1, T}).masked_fill_(padding.view({D, 1, 1, T}), -1e9);
}

TaskHeadImpl::TaskHeadImpl(int64_t task_dim, int64_t features, int64_t task_embed, int64_t hidden)
    : task_embed_(register_module("task_embed",
                                  torch::nn::Linear(std::max<int64_t>(1, task_dim), task_embed))),
      out1_(register_module("out1", torch::nn::Linear(features + task_embed, hidden))),
      out2_(register_module("out2", torch::nn::Linear(hidden, 1))) {}

torch::Tensor task_input(const torch::Tensor& task_param) {
  return task_param.size(1) == 0 ? torch::zeros({task_param.size(0), 1}) : task_param;
}

torch::Tensor TaskHeadImpl::embed_task(const torch::Tensor& task_param) {
  if (fused_)
    return fused::linear(task_input(task_param), task_embed_->weight, task_embed_->bias, true);
  return F::leaky_relu(task_embed_(task_input(task_param)));
}

torch::Tensor TaskHeadImpl::forward(const torch::Tensor& x, const torch::Tensor& task) {
  const torch::Tensor t = task.unsqueeze(1).expand({x.size(0), x.size(1), task.size(1)});
  const torch::Tensor joined = torch::cat({x, t}, -1);
  if (fused_)
    return fused::linear(fused::linear(joined, out1_->weight, out1_->bias, true), out2_->weight,
                         out2_->bias, false)
        .squeeze(-1);
  return out2_(F::leaky_relu(out1_(joined))).squeeze(-1);
}

FeedForwardBlockImpl::FeedForwardBlockImpl(int64_t dim, int64_t hidden, double dropout)
    : fc1_(register_module("fc1", torch::nn::Linear(dim, hidden))),
      fc2_(register_module("fc2", torch::nn::Linear(hidden, dim))),
      norm_(register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})))),
      dropout_(register_module("dropout", torch::nn::Dropout(dropout))) {}

torch::Tensor FeedForwardBlockImpl::forward(const torch::Tensor& x) {
  if (fused_)
    return fused::residual_norm(x, fused::linear(x, fc1_->weight, fc1_->bias, true), fc2_->weight,
                                fc2_->bias, norm_->weight, norm_->bias, dropout_->options.p(),
                                is_training());
  return norm_(x + dropout_(fc2_(F::leaky_relu(fc1_(x)))));
}

void FeedForwardBlockImpl::forward_rows(const float* x, int64_t rows, float* y) {
  const int64_t dim = fc2_->weight.size(0), hidden = fc1_->weight.size(0);
  std::vector<float> h(static_cast<size_t>(rows * hidden)),
      scratch(static_cast<size_t>(rows * dim));
  fused::rows::linear(x, rows, fc1_->weight, fc1_->bias, true, 1.0f, h.data());
  fused::rows::residual_norm(x, h.data(), rows, fc2_->weight, fc2_->bias, norm_->weight,
                             norm_->bias, scratch.data(), y);
}

TokenEncoderImpl::TokenEncoderImpl(int64_t in, int64_t dim, int64_t hidden, int64_t layers,
                                   double dropout)
    : embed_(register_module("embed", torch::nn::Linear(in, dim))) {
  for (int64_t i = 0; i < layers; ++i) blocks_->push_back(FeedForwardBlock(dim, hidden, dropout));
  register_module("blocks", blocks_);
}

torch::Tensor TokenEncoderImpl::forward(const torch::Tensor& x) {
  torch::Tensor h =
      fused_ ? fused::linear(x, embed_->weight, embed_->bias, true) : F::leaky_relu(embed_(x));
  for (const auto& block : *blocks_) h = block->as<FeedForwardBlock>()->forward(h);
  return h;
}

void TokenEncoderImpl::forward_rows(const float* x, int64_t rows, float* y) {
  const size_t n = static_cast<size_t>(rows * dim());
  std::vector<float> a(n), b(n);
  fused::rows::linear(x, rows, embed_->weight, embed_->bias, true, 1.0f, a.data());
  for (const auto& block : *blocks_) {
    block->as<FeedForwardBlock>()->forward_rows(a.data(), rows, b.data());
    a.swap(b);
  }
  std::copy(a.begin(), a.end(), y);
}

DemoAttentionLayerImpl::DemoAttentionLayerImpl(int64_t dim, int64_t heads, int64_t hidden,
                                               double dropout)
    : heads_(heads), head_dim_(dim / heads) {
  if (heads < 1 || dim % heads != 0)
    throw core::Error("", "heads",
                      "the embedding dimension " + std::to_string(dim) +
                          " must be a multiple of the number of heads " + std::to_string(heads));
  wq_ = register_module("wq", torch::nn::Linear(dim, dim));
  wk_ = register_module("wk", torch::nn::Linear(dim, dim));
  wv_ = register_module("wv", torch::nn::Linear(dim, dim));
  wo_ = register_module("wo", torch::nn::Linear(dim, dim));
  norm_ = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  dropout_ = register_module("dropout", torch::nn::Dropout(dropout));
  feed_forward_ = register_module("feed_forward", FeedForwardBlock(dim, hidden, dropout));
}

torch::Tensor DemoAttentionLayerImpl::split_heads(const torch::Tensor& x) const {
  return x.view({x.size(0), x.size(1), heads_, head_dim_}).transpose(1, 2);
}

torch::Tensor DemoAttentionLayerImpl::project_keys(const torch::Tensor& keys) {
  return split_heads(fused_ ? fused::linear(keys, wk_->weight, wk_->bias, false) : wk_(keys));
}

torch::Tensor DemoAttentionLayerImpl::project_values(const torch::Tensor& values) {
  return split_heads(fused_ ? fused::linear(values, wv_->weight, wv_->bias, false) : wv_(values));
}

torch::Tensor DemoAttentionLayerImpl::forward(const torch::Tensor& query, const torch::Tensor& keys,
                                              const torch::Tensor& values,
                                              const torch::Tensor& bias, torch::Tensor* weights) {
  const int64_t D = query.size(0), n = query.size(1);
  // The 1/√hd scale goes on the query (n·d values) and the padding is one additive bias per
  // demo (attention_bias); attend() runs the products and the softmax group by group, and writes
  // its output in q's (D, n, h, hd) layout, so the transpose and reshape below are views.
  const double scale = 1.0 / std::sqrt(static_cast<double>(head_dim_));
  const torch::Tensor q = split_heads(
      fused_ ? fused::linear(query, wq_->weight, wq_->bias, false, scale) : wq_(query) * scale);
  const torch::Tensor attended = attend(q, keys, values, bias, weights)  // (D, h, n, hd)
                                     .transpose(1, 2)
                                     .reshape({D, n, heads_ * head_dim_});
  if (fused_)
    return feed_forward_(fused::residual_norm(query, attended, wo_->weight, wo_->bias,
                                              norm_->weight, norm_->bias, dropout_->options.p(),
                                              is_training()));
  return feed_forward_(norm_(query + dropout_(wo_(attended))));
}

void DemoAttentionLayerImpl::forward_rows(const float* x, int64_t rows, const int64_t* demo,
                                          const torch::Tensor& keys, const torch::Tensor& values,
                                          const torch::Tensor& bias, float* y) {
  const int64_t dim = heads_ * head_dim_;
  const size_t n = static_cast<size_t>(rows * dim);
  std::vector<float> q(n), attended(n), mid(n);
  const float scale = static_cast<float>(1.0 / std::sqrt(static_cast<double>(head_dim_)));
  fused::rows::linear(x, rows, wq_->weight, wq_->bias, false, scale, q.data());
  attend_rows(q.data(), rows, demo, keys, values, bias, attended.data());
  // q is spent: it is the add & norm's scratch
  fused::rows::residual_norm(x, attended.data(), rows, wo_->weight, wo_->bias, norm_->weight,
                             norm_->bias, q.data(), mid.data());
  feed_forward_->forward_rows(mid.data(), rows, y);
}

std::vector<DemoAttentionLayer> attention_layers(torch::nn::Module& owner, const std::string& name,
                                                 int64_t count, int64_t dim, int64_t heads,
                                                 int64_t hidden, double dropout) {
  std::vector<DemoAttentionLayer> layers;
  for (int64_t i = 0; i < count; ++i)
    layers.push_back(owner.register_module(name + std::to_string(i),
                                           DemoAttentionLayer(dim, heads, hidden, dropout)));
  return layers;
}

}  // namespace itorl::models
