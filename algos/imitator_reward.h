#pragma once
// algos::ImitatorReward: R_Itor of the paper (Eq. 1, App. B).
//
//   R(s, a) = 1 - min{ d(s̄, s)² + d(ā, a)² / exp(d(s̄, s)²), η } + α R_ω(s, a)
//
// with (s̄, ā) the expert pair whose state is nearest to s, distances taken in the env's
// feature space (the maze: true position, also when the observation hides it). Ablations:
// itor = false keeps only α R_ω (the ending reward), clip = false sets η = ∞.

#include <nlohmann/json.hpp>

#include "core/demo.h"

namespace itorl::algos {

struct RewardOptions {
  bool itor = true;    ///< false: the ending reward only (ablation "DAAC w/o ItorL reward")
  bool clip = true;    ///< false: η = ∞ (ablation "DAAC w/o clip")
  double eta = 2.0;    ///< η, the clip of the distance penalty (paper Table 4)
  double alpha = 100;  ///< α = 1 / (c (1 - γ)) = 100 for c = 1, γ = 0.99 (paper Table 4)
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(RewardOptions, itor, clip, eta, alpha)

/// Stateless and thread-safe.
class ImitatorReward {
 public:
  explicit ImitatorReward(RewardOptions options) : options_(options) {}
  /// R for taking `action` (A) at the point `feature` (F) of `demo`'s task, the env returning
  /// `env_reward` (R_ω).
  double operator()(const core::Demo& demo, const float* feature, const float* action,
                    double env_reward) const;
  const RewardOptions& options() const { return options_; }

 private:
  RewardOptions options_;
};

}  // namespace itorl::algos
