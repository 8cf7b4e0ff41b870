// The fused layers (models/fused_layers.h) against torch's operators, forward and backward, at
// the reduced networks' shapes in an update: 2 critic members over 455 rows (5 demos × 40 steps
// of the actor on the demo plus 255 samples), 64 → 128 features. torch runs on ITORL_THREADS
// threads (default 1).
//
//   BM_FeedForward<Torch|Fused>: LN(x + FF(x)) with LeakyReLU, no dropout, the ensemble's layout
//                                 (E, rows, 64) (range 0: one network, 1: 2 members).
//   BM_Linear<Torch|Fused>:      a 64 → 128 layer with LeakyReLU (range as above).

#include <benchmark/benchmark.h>

#include "models/fused_layers.h"
#include "sac_fixture.h"

namespace {
using namespace itorl;
namespace F = torch::nn::functional;

constexpr int64_t kRows = 455, kDim = 64, kHidden = 128;

torch::Tensor linear_torch(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  if (w.dim() == 2) return F::linear(x, w, b);
  return torch::baddbmm(b.unsqueeze(1), x, w.transpose(1, 2));
}

struct Params {
  torch::Tensor x, w1, b1, w2, b2, g, beta;
  explicit Params(int64_t E) {
    const auto shape = [&](std::vector<int64_t> s) {
      if (E > 1) s.insert(s.begin(), E);
      return s;
    };
    x = torch::randn(shape({kRows, kDim}), torch::requires_grad());
    w1 = torch::randn(shape({kHidden, kDim}), torch::requires_grad());
    b1 = torch::randn(shape({kHidden}), torch::requires_grad());
    w2 = torch::randn(shape({kDim, kHidden}), torch::requires_grad());
    b2 = torch::randn(shape({kDim}), torch::requires_grad());
    g = torch::ones(shape({kDim}), torch::requires_grad());
    beta = torch::zeros(shape({kDim}), torch::requires_grad());
  }
};

template <bool kFused>
void BM_Linear(benchmark::State& state) {
  bench::set_threads();
  torch::manual_seed(0);
  Params p(state.range(0) ? 2 : 1);
  for (auto _ : state) {
    const torch::Tensor y = kFused ? models::fused::linear(p.x, p.w1, p.b1, true)
                                   : F::leaky_relu(linear_torch(p.x, p.w1, p.b1));
    y.sum().backward();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_TEMPLATE(BM_Linear, false)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_Linear, true)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

template <bool kFused>
void BM_FeedForward(benchmark::State& state) {
  bench::set_threads();
  torch::manual_seed(0);
  const bool ensemble = state.range(0) != 0;
  Params p(ensemble ? 2 : 1);
  const auto per_member = [&](const torch::Tensor& t) { return ensemble ? t.unsqueeze(1) : t; };
  for (auto _ : state) {
    torch::Tensor y;
    if (kFused) {
      y = models::fused::residual_norm(p.x, models::fused::linear(p.x, p.w1, p.b1, true), p.w2,
                                       p.b2, p.g, p.beta, 0.0, true);
    } else {
      const torch::Tensor u =
          linear_torch(F::leaky_relu(linear_torch(p.x, p.w1, p.b1)), p.w2, p.b2);
      y = torch::addcmul(per_member(p.beta), torch::layer_norm(p.x + u, {kDim}), per_member(p.g));
    }
    y.sum().backward();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_TEMPLATE(BM_FeedForward, false)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_FeedForward, true)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
