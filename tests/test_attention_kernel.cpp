#include <gtest/gtest.h>

#include <stdexcept>

#include "models/attention_kernel.h"
#include "models/layers.h"

// models::attend computes what torch's own softmax(q kᵀ + bias) v computes, forward and every
// gradient, within 1e-5: on the layouts the networks hand it (heads split by a transposed view,
// keys broadcast over ensemble members, padded demos, one query row) and on two threads.
// The padding test below fails if the padded steps' weight is not exactly 0.

using itorl::models::attend;

namespace {

torch::Tensor reference(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                        const torch::Tensor& bias, torch::Tensor* weights = nullptr) {
  const torch::Tensor w = torch::softmax(torch::matmul(q, k.transpose(-2, -1)) + bias, -1);
  if (weights) *weights = w;
  return torch::matmul(w, v);
}

float max_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<float>();
}

struct Inputs {
  torch::Tensor q, k, v;
};

Inputs leaves(const Inputs& in) {
  return {in.q.detach().clone().requires_grad_(true), in.k.detach().clone().requires_grad_(true),
          in.v.detach().clone().requires_grad_(true)};
}

// Outputs, weights and the gradients of a random linear loss agree with the reference's.
void expect_same(const Inputs& in, const torch::Tensor& bias,
                 const std::function<torch::Tensor(const torch::Tensor&)>& view_q = nullptr,
                 const std::function<torch::Tensor(const torch::Tensor&)>& view_kv = nullptr) {
  const auto qv = [&](const torch::Tensor& t) { return view_q ? view_q(t) : t; };
  const auto kvv = [&](const torch::Tensor& t) { return view_kv ? view_kv(t) : t; };
  Inputs a = leaves(in), b = leaves(in);
  torch::Tensor wa, wb;
  const torch::Tensor oa = attend(qv(a.q), kvv(a.k), kvv(a.v), bias, &wa);
  const torch::Tensor ob = reference(qv(b.q), kvv(b.k), kvv(b.v), bias, &wb);
  ASSERT_EQ(oa.sizes(), ob.sizes());
  EXPECT_LT(max_diff(oa, ob), 1e-5);
  EXPECT_LT(max_diff(wa, wb), 1e-5);
  EXPECT_FALSE(wa.requires_grad());
  const torch::Tensor g = torch::randn(oa.sizes());
  (oa * g).sum().backward();
  (ob * g).sum().backward();
  EXPECT_LT(max_diff(a.q.grad(), b.q.grad()), 1e-5);
  EXPECT_LT(max_diff(a.k.grad(), b.k.grad()), 1e-5);
  EXPECT_LT(max_diff(a.v.grad(), b.v.grad()), 1e-5);
  EXPECT_GT(a.k.grad().abs().sum().item<float>(), 0.f);  // the gradients are not all zero
}

// The padding of attention_bias: demo 1 has its last 3 steps padded.
torch::Tensor padded_bias(int64_t D, int64_t T) {
  torch::Tensor padding = torch::zeros({D, T}, torch::kBool);
  padding[1].slice(0, T - 3).fill_(true);
  return itorl::models::attention_bias(padding);  // (D, 1, 1, T)
}

}  // namespace

TEST(AttentionKernel, MatchesTorchOnContiguousGroupsWithPadding) {
  torch::manual_seed(0);
  const int64_t D = 3, h = 2, n = 5, T = 7, d = 4;
  expect_same({torch::randn({D, h, n, d}), torch::randn({D, h, T, d}), torch::randn({D, h, T, d})},
              padded_bias(D, T));
}

TEST(AttentionKernel, PaddedStepsGetNoWeight) {
  torch::manual_seed(1);
  const int64_t D = 3, h = 2, n = 5, T = 7, d = 4;
  torch::Tensor w;
  attend(torch::randn({D, h, n, d}), torch::randn({D, h, T, d}), torch::randn({D, h, T, d}),
         padded_bias(D, T), &w);
  EXPECT_EQ(w[1].slice(-1, T - 3).abs().max().item<float>(), 0.f);
  EXPECT_LT(max_diff(w.sum(-1), torch::ones({D, h, n})), 1e-6);
}

TEST(AttentionKernel, MatchesTorchOnHeadsSplitByATransposedView) {
  torch::manual_seed(2);
  const int64_t D = 2, h = 4, n = 6, T = 5, hd = 3;
  // As DemoAttentionLayer::split_heads: (D, n, h·hd) viewed as (D, h, n, hd), not contiguous.
  const auto split = [&](const torch::Tensor& x) {
    return x.view({D, x.size(1), h, hd}).transpose(1, 2);
  };
  expect_same(
      {torch::randn({D, n, h * hd}), torch::randn({D, T, h * hd}), torch::randn({D, T, h * hd})},
      padded_bias(D, T), split, split);
}

TEST(AttentionKernel, MatchesTorchWithKeysBroadcastOverMembers) {
  torch::manual_seed(3);
  const int64_t E = 2, D = 3, h = 2, n = 4, T = 6, d = 4;
  // Queries of 2 members, keys and values shared by both (a stride-0 member dimension); the
  // keys' gradient sums the members'.
  const auto shared = [&](const torch::Tensor& x) {
    return x.unsqueeze(0).expand({E, D, h, T, d});
  };
  expect_same(
      {torch::randn({E, D, h, n, d}), torch::randn({D, h, T, d}), torch::randn({D, h, T, d})},
      padded_bias(D, T), nullptr, shared);
}

TEST(AttentionKernel, MatchesTorchForOneQueryRow) {  // acting: one state per demo
  torch::manual_seed(5);
  const int64_t D = 3, h = 4, T = 6, d = 2;
  expect_same({torch::randn({D, h, 1, d}), torch::randn({D, h, T, d}), torch::randn({D, h, T, d})},
              padded_bias(D, T));
}

TEST(AttentionKernel, MatchesTorchOnTwoThreads) {
  torch::manual_seed(4);
  const int at_start = torch::get_num_threads();
  torch::set_num_threads(2);
  const int64_t D = 5, h = 8, n = 9, T = 11, d = 8;  // 40 groups: several parallel tasks
  expect_same({torch::randn({D, h, n, d}), torch::randn({D, h, T, d}), torch::randn({D, h, T, d})},
              padded_bias(D, T));
  torch::set_num_threads(at_start);
}

TEST(AttentionKernel, RefusesShapesThatDoNotFit) {
  EXPECT_THROW(attend(torch::randn({2, 3, 4}), torch::randn({2, 5, 3}), torch::randn({2, 5, 4}),
                      torch::zeros({2, 1, 5})),
               std::invalid_argument);
  EXPECT_THROW(attend(torch::randn({2, 3, 4}).to(torch::kDouble), torch::randn({2, 5, 4}),
                      torch::randn({2, 5, 4}), torch::zeros({2, 1, 5})),
               std::invalid_argument);
}
