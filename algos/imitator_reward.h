#pragma once
// algos::ImitatorReward: R_Itor of the paper (Eq. 1, App. B).
//
//   R(s, a) = 1 - min{ d(s̄, s)² + d(ā, a)² / exp(d(s̄, s)²), η } + α R_ω(s, a)
//
// with (s̄, ā) the expert pair whose state is nearest to s, distances taken in the env's
// feature space (the maze: true position, also when the observation hides it). Ablations:
// itor = false keeps only α R_ω (the ending reward), clip = false sets η = ∞.
// feature_scale k measures d(s̄, s) in units of 1/k of the env's features (k d in place of d);
// the nearest pair does not change, only how steeply the state term rises against η and the
// action term (the env's unit is 1 dm on the robot domains, where a 2 cm miss costs 0.04).
//
// variant "reference" is the public reference's maze reward instead (its `bound` reward
// function, configs/maze_mt.yml; ../shared/FACTS.md), for comparing the two:
//
//   R = ( 1 - min{ d(s̄, s) + d(ā, a) / exp(d(s̄, s)), η } + [ended] · 20 · progress + G ) / 10
//
// with unsquared distances, progress = (k + 1) / T for the nearest pair k of a demo of T steps
// (0 when the penalty exceeds η), paid once when the episode ends (success, death or time limit),
// and G = +100 on success, `reference_death` (-20, what the reference runs; its config says -2)
// on death, 0 otherwise. So death costs little against success, where Eq. 1 with c = 1 makes it
// cost as much as success earns. Success and death are read from the sign of the env's ending
// reward (±c); reward.alpha is not used.

#include <string>

#include <nlohmann/json.hpp>

#include "core/demo.h"

namespace itorl::algos {

struct RewardOptions {
  bool itor = true;    ///< false: the ending reward only (ablation "DAAC w/o ItorL reward")
  bool clip = true;    ///< false: η = ∞ (ablation "DAAC w/o clip")
  double eta = 2.0;    ///< η, the clip of the distance penalty (paper Table 4)
  double alpha = 100;  ///< α = 1 / (c (1 - γ)) = 100 for c = 1, γ = 0.99 (paper Table 4)
  std::string variant = "paper";  ///< "paper" (Eq. 1) or "reference" (the reference's maze reward)
  double reference_death = -20;   ///< variant "reference": G on death (before the division by 10)
  double feature_scale = 1.0;     ///< k: the state distance is k d(s̄, s) (1: the env's unit)
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(RewardOptions, itor, clip, eta, alpha, variant,
                                                reference_death, feature_scale)

/// Checks the options; an Error names the key ("reward.variant").
void validate(const RewardOptions& options);

/// R_Itor's distance penalty of one step in its two terms, before the clip: variant "paper"
/// d_s = k² d(s̄, s)² and d_a = d(ā, a)² / exp(d_s); "reference" their unsquared forms. What a
/// training's metrics report (itor_state, itor_action, itor_clipped), to see which term R_Itor
/// is made of and how often η binds.
struct RewardTerms {
  double state = 0;
  double action = 0;
  bool clipped = false;  ///< the penalty reached η (clip on)
};

/// Stateless and thread-safe.
class ImitatorReward {
 public:
  /// An Error (validate) for options that mean nothing.
  explicit ImitatorReward(RewardOptions options);
  /// R for taking `action` (A) at the point `feature` (F) of `demo`'s task, the env returning
  /// `env_reward` (R_ω); `ended`: the step ended the episode (terminated or truncated; only
  /// variant "reference" reads it). With `terms` (and itor on) it receives the penalty's terms.
  double operator()(const core::Demo& demo, const float* feature, const float* action,
                    double env_reward, bool ended = false, RewardTerms* terms = nullptr) const;
  const RewardOptions& options() const { return options_; }

 private:
  RewardOptions options_;
  bool reference_ = false;
};

}  // namespace itorl::algos
