#pragma once
// algos::DemoSampler: which training demo the next episode follows. Uniform (the paper), or a
// share of the draws in proportion to each demo's recent failure rate (the public reference's
// task sampler: what fails is practised more).

#include <cstdint>
#include <vector>

#include "core/rng.h"

namespace itorl::algos {

class DemoSampler {
 public:
  /// `demos` training demos; `failure_weighted` in [0, 1], the share of weighted draws;
  /// `window` >= 1, the episodes per demo a failure rate is taken over. An Error names the key
  /// (train.failure_weighted, train.failure_window).
  DemoSampler(int demos, double failure_weighted, int window);

  /// A demo index. Uniform draws take one number from `rng` (`rng.below(demos)`), so a sampler
  /// with failure_weighted 0 draws what the uniform sampler always drew.
  int draw(core::Rng& rng) const;
  /// The outcome of an episode that followed demo `demo` (kept only with weighted draws).
  void record(int demo, bool success);

  /// Demo d's failure rate over its last `window` episodes; 1 for a demo not yet tried.
  double failure_rate(int demo) const;
  bool weighted() const { return share_ > 0; }
  int demos() const { return demos_; }
  int window() const { return window_; }

  /// Demo d's recorded outcomes, oldest first (1 failed, 0 succeeded; at most `window`).
  const std::vector<uint8_t>& outcomes(int demo) const;
  /// Restores them (a checkpoint's); an Error if there are more than the window or a value is
  /// not 0 or 1.
  void set_outcomes(int demo, std::vector<uint8_t> outcomes);

 private:
  int demos_, window_;
  double share_;
  std::vector<std::vector<uint8_t>> outcomes_;  // per demo, with weighted draws only
  std::vector<int> failures_;                   // per demo: the 1s among its outcomes
};

}  // namespace itorl::algos
