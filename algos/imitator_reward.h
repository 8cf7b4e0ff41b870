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
//
// progress p > 0 adds the reference's robot progress term (its get_robot_origin_ilr_reward,
// distance_weight 20) to Eq. 1: when the step ends the episode, + p (k + 1) / T for the nearest
// pair k of a demo of T steps, 0 when the penalty reaches η. An agent parked on a state the demo
// passes through (the expert holding still while the fingers close: App. B's C-states) then
// earns less at its time limit than one that went on.
//
// normalize = true measures both distances in normalised units, as the paper's d_l2 between
// normalised vectors (App. B), so that metres, radians and a gripper's open/close count alike:
//
//   d(s̄, s)² = k² Σ_g mean_{i ∈ g} w_i ((s̄_i - s_i) / σ_i)²,   d(ā, a)² = w_a mean_j (u(ā)_j -
//   u(a)_j)²
//
// σ_i each feature's std on the training demos (floored at kFeatureStdFloor × their median, so
// a feature the demos never move, such as a clutter cube's height, still counts), the groups g
// the features' name prefixes before the first '_' (manip: palm, object0, object1, ..., fingers;
// so each group weighs the same whatever its size), w_i `feature_weights` (default 1);
// u(a)_j = (a_j - m_j) / h_j, the action in its range's half-widths about its midpoint, and for
// a channel in `sign_actions` (manip's gripper, which only closes for a > 0) ±1 by the side of
// the midpoint it falls on: what it does, not its magnitude. The nearest pair is the nearest
// in this metric.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/demo.h"
#include "envs/env.h"

namespace itorl::algos {

struct RewardOptions {
  bool itor = true;    ///< false: the ending reward only (ablation "DAAC w/o ItorL reward")
  bool clip = true;    ///< false: η = ∞ (ablation "DAAC w/o clip")
  double eta = 2.0;    ///< η, the clip of the distance penalty (paper Table 4)
  double alpha = 100;  ///< α = 1 / (c (1 - γ)) = 100 for c = 1, γ = 0.99 (paper Table 4)
  std::string variant = "paper";  ///< "paper" (Eq. 1) or "reference" (the reference's maze reward)
  double reference_death = -20;   ///< variant "reference": G on death (before the division by 10)
  double feature_scale = 1.0;     ///< k: the state distance is k d(s̄, s) (1: the env's unit)
  bool normalize = false;         ///< distances in normalised units (above); false: the env's units
  std::vector<double> feature_weights;  ///< normalize: w_i, one per feature (empty: all 1)
  double action_weight = 1.0;           ///< normalize: w_a, the action term's weight
  std::vector<int> sign_actions;        ///< normalize: action channels that act by their sign
  double progress = 0;  ///< p: variant "paper", the progress term's weight at an episode's end

  /// The valid interval of each numeric field (core::Config::set_ranges' form: "[lo, hi]",
  /// "(lo, hi]"), beside its default: what the config accepts for this section.
  static nlohmann::json ranges() {
    return {{"eta", "(0, 1e6]"},
            {"alpha", "[0, 1e9]"},
            {"reference_death", "[-1e6, 0]"},
            {"feature_scale", "(0, 1e6]"},
            {"action_weight", "[0, 1e6]"},
            {"progress", "[0, 1e6]"}};
  }
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(RewardOptions, itor, clip, eta, alpha, variant,
                                                reference_death, feature_scale, normalize,
                                                feature_weights, action_weight, sign_actions,
                                                progress)

/// normalize: a feature's σ is at least this times the median of the features' stds.
inline constexpr double kFeatureStdFloor = 0.1;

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

/// What normalize measures in, fixed at start-up from the env's spec and the training demos:
/// the squared distances are Σ_i feature[i] Δf_i² and Σ_j action[j] Δu_j².
struct RewardScales {
  std::vector<double> feature;      ///< (F) k² w_i / (|g(i)| σ_i²)
  std::vector<double> action;       ///< (A) w_a / A
  std::vector<double> action_mid;   ///< (A) m_j
  std::vector<double> action_half;  ///< (A) h_j
  std::vector<bool> sign;           ///< (A) the channel acts by its sign
  std::vector<double> feature_std;  ///< (F) σ_i, floored (for reports)
};
/// The scales of `options` (normalize) for an env of `spec` trained on `demos`; an Error names
/// the key (reward.feature_weights: one per feature; reward.sign_actions: an action index).
RewardScales reward_scales(const RewardOptions& options, const envs::EnvSpec& spec,
                           const std::vector<const core::Demo*>& demos);

/// Stateless and thread-safe.
class ImitatorReward {
 public:
  /// An Error (validate) for options that mean nothing; normalize needs the constructor below.
  explicit ImitatorReward(RewardOptions options);
  /// With normalize, its scales for `spec` and the training `demos` (reward_scales); without,
  /// the same as the constructor above.
  ImitatorReward(RewardOptions options, const envs::EnvSpec& spec,
                 const std::vector<const core::Demo*>& demos);
  /// R for taking `action` (A) at the point `feature` (F) of `demo`'s task, the env returning
  /// `env_reward` (R_ω); `ended`: the step ended the episode (terminated or truncated; only
  /// variant "reference" reads it). With `terms` (and itor on) it receives the penalty's terms.
  double operator()(const core::Demo& demo, const float* feature, const float* action,
                    double env_reward, bool ended = false, RewardTerms* terms = nullptr) const;
  const RewardOptions& options() const { return options_; }
  /// normalize's scales (empty without normalize).
  const RewardScales& scales() const { return scales_; }

 private:
  /// d(s̄, s)² (scaled) to the nearest pair, and that pair's index.
  Eigen::Index nearest(const core::Demo& demo, const float* feature, double* squared) const;
  double action_distance(const core::Demo& demo, Eigen::Index step, const float* action) const;

  RewardOptions options_;
  RewardScales scales_;
  bool reference_ = false;
};

}  // namespace itorl::algos
