#include <gtest/gtest.h>

#include "models/attention_kernel.h"
#include "models/flop_counter.h"

// models::FlopCounter counts 2·M·N·K per matrix product exactly once (bmm calls a product per
// batch inside: not counted twice), the backward's products too, the attention core's own loop,
// and layer norms; nothing outside its lifetime or on another counter.

using itorl::models::add_flops;
using itorl::models::FlopCounter;
using itorl::models::FlopKind;

TEST(FlopCounter, CountsALinearLayerForwardAndBothBackwardProducts) {
  torch::nn::Linear fc(32, 16);
  const torch::Tensor x = torch::randn({8, 32}, torch::requires_grad());
  FlopCounter counter;
  torch::Tensor y = fc(x);
  EXPECT_DOUBLE_EQ(counter.count().of(FlopKind::kLinear), 2.0 * 8 * 32 * 16);
  y.sum().backward();  // d weight and d x: two more products of the same size
  EXPECT_DOUBLE_EQ(counter.count().of(FlopKind::kLinear), 3 * 2.0 * 8 * 32 * 16);
  EXPECT_GT(counter.count().operators, 3);
}

TEST(FlopCounter, CountsABatchedProductOnceThoughItRunsAProductPerBatch) {
  const torch::Tensor a = torch::randn({3, 5, 7}), b = torch::randn({3, 7, 4});
  const torch::Tensor c = torch::randn({3, 5, 4});
  FlopCounter counter;
  torch::bmm(a, b);
  EXPECT_DOUBLE_EQ(counter.count().of(FlopKind::kLinear), 2.0 * 3 * 5 * 7 * 4);
  torch::baddbmm(c, a, b);
  EXPECT_DOUBLE_EQ(counter.count().of(FlopKind::kLinear), 2 * 2.0 * 3 * 5 * 7 * 4);
  torch::matmul(a, b);  // matmul is a composite of bmm: counted once
  EXPECT_DOUBLE_EQ(counter.count().of(FlopKind::kLinear), 3 * 2.0 * 3 * 5 * 7 * 4);
}

TEST(FlopCounter, CountsTheAttentionCoreItsBackwardAndLayerNorm) {
  const int64_t G = 6, n = 5, T = 9, d = 4;
  const torch::Tensor q = torch::randn({G, n, d}, torch::requires_grad());
  const torch::Tensor k = torch::randn({G, T, d}, torch::requires_grad());
  const torch::Tensor v = torch::randn({G, T, d}, torch::requires_grad());
  FlopCounter counter;
  torch::Tensor out = itorl::models::attend(q, k, v, torch::zeros({G, 1, T}));
  EXPECT_DOUBLE_EQ(counter.count().of(FlopKind::kAttention), 4.0 * G * n * T * d);
  out.sum().backward();
  EXPECT_DOUBLE_EQ(counter.count().of(FlopKind::kAttention), 12.0 * G * n * T * d);
  EXPECT_DOUBLE_EQ(counter.count().of(FlopKind::kLinear), 0.0);

  const torch::Tensor x = torch::randn({10, 8});
  torch::layer_norm(x, {8});
  EXPECT_DOUBLE_EQ(counter.count().of(FlopKind::kLayerNorm), 5.0 * 80);
}

TEST(FlopCounter, CountsNothingOutsideItsLifeAndNestsIntoTheOuterCounter) {
  const torch::Tensor a = torch::randn({4, 6}), b = torch::randn({6, 2});
  add_flops(FlopKind::kLinear, 1e9);  // no counter: dropped
  torch::mm(a, b);
  FlopCounter outer;
  EXPECT_EQ(outer.count().total(), 0.0);
  EXPECT_EQ(outer.count().operators, 0);
  {
    FlopCounter inner;
    torch::mm(a, b);
    add_flops(FlopKind::kAttention, 10);
    EXPECT_DOUBLE_EQ(inner.count().of(FlopKind::kLinear), 2.0 * 4 * 6 * 2);
    EXPECT_DOUBLE_EQ(outer.count().total(), 0.0);  // the innermost counter gets it
  }
  EXPECT_DOUBLE_EQ(outer.count().of(FlopKind::kLinear), 2.0 * 4 * 6 * 2);
  EXPECT_DOUBLE_EQ(outer.count().of(FlopKind::kAttention), 10);
  torch::mm(a, b);
  EXPECT_DOUBLE_EQ(outer.count().of(FlopKind::kLinear), 2 * 2.0 * 4 * 6 * 2);
}

TEST(FlopCounter, AfterTheCounterEndsOperatorsAreNoLongerSeen) {
  const torch::Tensor a = torch::randn({4, 6}), b = torch::randn({6, 2});
  { FlopCounter first; }
  torch::mm(a, b);
  FlopCounter second;
  EXPECT_EQ(second.count().operators, 0);
  EXPECT_EQ(second.count().total(), 0.0);
}

TEST(FlopCounter, MeasuresAPlausibleMatrixProductPeak) {
  const double peak = itorl::models::sgemm_peak_gflops(2);
  EXPECT_GT(peak, 0.5);     // even the reference BLAS does several GFLOP/s
  EXPECT_LT(peak, 5000.0);  // two cores of this kind do not
}
