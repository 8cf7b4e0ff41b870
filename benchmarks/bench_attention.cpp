// The attention core softmax(q kᵀ + bias) v, torch's operators (matmul, add, softmax) against
// models::attend, at the shapes the networks run it at. Heads are split by a transposed view
// as DemoAttentionLayer does. torch runs on ITORL_THREADS threads (default 1).
//
//   BM_Attention<Torch|Kernel>/0: reduced critics in an update, forward and backward:
//                                 2 members × 5 demos × 4 heads, 51 rows, 41 steps, head dim 16.
//   .../1: the paper's actor in an update (6 demos × 64 heads, 298 rows, 41 steps, head dim 2).
//   .../2: the paper's actor acting: one row, 64 heads, no gradient (BM_Inference's layers).
//   .../3: the paper's critics in an update: 2 members × 6 demos × 16 heads, 298 rows, dim 8.

#include <benchmark/benchmark.h>

#include "models/attention_kernel.h"
#include "models/layers.h"
#include "sac_fixture.h"

namespace {
using namespace itorl;

struct Shape {
  int64_t lead, heads, rows, steps, head_dim;
  bool backward;
};
const Shape kShapes[] = {{10, 4, 51, 41, 16, true},
                         {6, 64, 298, 41, 2, true},
                         {1, 64, 1, 41, 2, false},
                         {12, 16, 298, 41, 8, true}};

torch::Tensor torch_attention(const torch::Tensor& q, const torch::Tensor& k,
                              const torch::Tensor& v, const torch::Tensor& bias) {
  return torch::matmul(torch::softmax(torch::matmul(q, k.transpose(-2, -1)) + bias, -1), v);
}

template <bool kKernel>
void BM_Attention(benchmark::State& state) {
  bench::set_threads();
  torch::manual_seed(0);
  const Shape s = kShapes[state.range(0)];
  const int64_t dim = s.heads * s.head_dim;
  const auto split = [&](const torch::Tensor& x) {
    return x.view({s.lead, x.size(1), s.heads, s.head_dim}).transpose(1, 2);
  };
  const torch::Tensor x = torch::randn({s.lead, s.rows, dim}).requires_grad_(s.backward);
  const torch::Tensor k = torch::randn({s.lead, s.steps, dim}).requires_grad_(s.backward);
  const torch::Tensor v = torch::randn({s.lead, s.steps, dim}).requires_grad_(s.backward);
  const torch::Tensor bias = models::attention_bias(torch::zeros({s.lead, s.steps}, torch::kBool));
  const torch::Tensor g = torch::randn({s.lead, s.heads, s.rows, s.head_dim});
  for (auto _ : state) {
    torch::AutoGradMode grad(s.backward);
    const torch::Tensor out = kKernel ? models::attend(split(x), split(k), split(v), bias)
                                      : torch_attention(split(x), split(k), split(v), bias);
    if (s.backward) (out * g).sum().backward();
    benchmark::DoNotOptimize(out.data_ptr());
  }
}
BENCHMARK_TEMPLATE(BM_Attention, false)
    ->Name("BM_AttentionTorch")
    ->DenseRange(0, 3)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Attention, true)
    ->Name("BM_AttentionKernel")
    ->DenseRange(0, 3)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
