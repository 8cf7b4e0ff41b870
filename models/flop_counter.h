#pragma once
// Counting an update's arithmetic: the floating-point operations of every matrix product and
// layer norm that runs on this thread while a FlopCounter is alive, by layer kind, and this
// machine's sgemm peak to compare them with (issue 47: the share of peak is the figure of merit
// of every speed benchmark).
//
// What is counted, and how:
// - linear: every outermost aten::mm / addmm / bmm / baddbmm / addbmm call (2·M·N·K; a product
//   that calls another, as bmm does per batch here, is counted once), forward and backward. In
//   the DA networks these are the linear layers: embeddings, projections, feed-forward, heads.
// - attention: the attention core's own BLAS loop (models::attend), which reports itself
//   (add_flops), forward (2 products) and backward (4 products).
// - layer norm: aten::native_layer_norm (5 per element) and its backward (8 per element), an
//   estimate of the work, not of what a kernel happens to do.
// Element-wise operators (activations, dropout, adds, the optimiser) are not counted as work;
// `operators` says how many calls ran in all, the per-call overhead the fused path removes.
// No torch in this header's users' interfaces beyond these plain numbers.

#include <array>
#include <cstdint>
#include <string>

namespace itorl::models {

enum class FlopKind { kLinear = 0, kAttention = 1, kLayerNorm = 2 };
inline constexpr int kFlopKinds = 3;
/// "linear", "attention", "layer norm".
const char* flop_kind_name(FlopKind kind);

struct FlopCount {
  std::array<double, kFlopKinds> flops{};  ///< by FlopKind
  int64_t operators = 0;                   ///< every operator call recorded, nested included
  double total() const { return flops[0] + flops[1] + flops[2]; }
  double of(FlopKind kind) const { return flops[static_cast<size_t>(kind)]; }
  FlopCount& operator+=(const FlopCount& other);
  /// "0.512 GFLOP (linear 0.401, attention 0.093, layer norm 0.018)"
  std::string describe() const;
};

/// Counts on the constructing thread (torch's CPU autograd runs a backward on the thread that
/// calls it) until destroyed. Counters nest: an inner one's counts are added to the outer's when
/// it ends; they must end in the reverse order of their start (scoped objects do). Costs a
/// callback per operator while alive: for measuring, not for every update. Not counted: 1-D
/// products (mv, dot), and attend's path for a single query row counts as linear.
class FlopCounter {
 public:
  FlopCounter();
  ~FlopCounter();
  FlopCounter(const FlopCounter&) = delete;
  FlopCounter& operator=(const FlopCounter&) = delete;
  const FlopCount& count() const { return count_; }

 private:
  friend void add_flops(FlopKind kind, double flops);
  friend struct FlopCallbacks;
  FlopCount count_;
  FlopCounter* outer_;
  uint64_t handle_ = 0;    // the outermost counter's callback
  int product_depth_ = 0;  // products in progress: an inner one is part of the outer's count
};

/// For kernels that torch's dispatcher does not see (models::attend): adds `flops` of `kind` to
/// this thread's innermost FlopCounter, if any. Near free without one.
void add_flops(FlopKind kind, double flops);

/// This machine's single-precision matrix-product rate at torch's current thread count: the best
/// of `repeats` 1024×1024 products through torch (the BLAS every linear layer calls), in GFLOP/s.
/// About 0.04 s per product on one core.
double sgemm_peak_gflops(int repeats = 5);

}  // namespace itorl::models
