#pragma once
// core::Rng: a small, fast, portable random generator (xoshiro256**, seeded by SplitMix64).
// Distributions are implemented here rather than taken from <random>, whose distributions are
// implementation-defined: a seed gives the same numbers with every compiler and library.

#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace itorl::core {

/// A seeded generator. split(stream) derives an independent generator from the seed alone
/// (not from how many numbers were drawn), so every env, thread and process gets its own
/// reproducible stream whatever order they are created in. Not thread-safe: one per thread.
class Rng {
 public:
  /// The generator's full state, for checkpoints.
  using State = std::array<uint64_t, 5>;  // 4 words of xoshiro state + the seed key

  explicit Rng(uint64_t seed = 0);

  /// An independent generator for sub-stream `stream` of this generator's seed.
  Rng split(uint64_t stream) const;
  /// The seed key this generator was created from (split() derives from it).
  uint64_t key() const { return key_; }

  /// 64 random bits.
  uint64_t next();
  /// Uniform in [0, 1).
  double uniform();
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi);
  /// Uniform integer in [0, n); n must be > 0.
  uint64_t below(uint64_t n);
  /// Standard normal N(0, 1) (Box-Muller; no cached second value, so the state is all here).
  double normal();
  /// True with probability p.
  bool bernoulli(double p);
  /// Shuffles `values` in place (Fisher-Yates).
  template <class T>
  void shuffle(std::vector<T>& values) {
    for (size_t i = values.size(); i > 1; --i) std::swap(values[i - 1], values[below(i)]);
  }

  /// The state, to save; set_state() restores it exactly.
  State state() const;
  void set_state(const State& state);

 private:
  std::array<uint64_t, 4> s_{};
  uint64_t key_ = 0;
};

/// SplitMix64 finaliser: a well-mixed 64-bit hash of `x`.
uint64_t mix64(uint64_t x);

}  // namespace itorl::core
