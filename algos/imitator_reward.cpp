#include "algos/imitator_reward.h"

#include <cmath>
#include <limits>

#include "core/error.h"

namespace itorl::algos {

void validate(const RewardOptions& o) {
  if (o.variant != "paper" && o.variant != "reference")
    throw core::Error("", "reward.variant",
                      "expected \"paper\" (Eq. 1) or \"reference\" (the public reference's maze "
                      "reward), got \"" +
                          o.variant + "\"");
  if (!std::isfinite(o.reference_death) || o.reference_death > 0 || o.reference_death < -1e6)
    throw core::Error("", "reward.reference_death",
                      "must be in [-1e6, 0], got " + core::format_number(o.reference_death));
  if (!std::isfinite(o.feature_scale) || o.feature_scale <= 0 || o.feature_scale > 1e6)
    throw core::Error("", "reward.feature_scale",
                      "must be in (0, 1e6], got " + core::format_number(o.feature_scale));
}

ImitatorReward::ImitatorReward(RewardOptions options)
    : options_(std::move(options)), reference_(options_.variant == "reference") {
  validate(options_);
}

double ImitatorReward::operator()(const core::Demo& demo, const float* feature, const float* action,
                                  double env_reward, bool ended, RewardTerms* terms) const {
  const double ending = reference_ ? (env_reward > 0   ? 100.0
                                      : env_reward < 0 ? options_.reference_death
                                                       : 0.0)
                                   : options_.alpha * env_reward;
  if (!options_.itor) return reference_ ? ending / 10 : ending;
  const Eigen::Index T = demo.actions.rows(), A = demo.actions.cols();
  double best = 0;
  const Eigen::Index nearest = core::nearest_step(demo, feature, &best);
  best *= options_.feature_scale * options_.feature_scale;  // d² in the scaled unit
  double da = 0;
  for (Eigen::Index i = 0; i < A; ++i) {
    const double diff = demo.actions(nearest, i) - action[i];
    da += diff * diff;
  }
  if (reference_) {
    const double ds = std::sqrt(best), action_term = std::sqrt(da) / std::exp(ds);
    const double penalty = ds + action_term;
    const double clipped = options_.clip ? std::min(penalty, options_.eta) : penalty;
    if (terms) *terms = {ds, action_term, options_.clip && penalty > options_.eta};
    const double progress =
        options_.clip && penalty > options_.eta ? 0.0 : static_cast<double>(nearest + 1) / T;
    return (1.0 - clipped + (ended ? 20.0 * progress : 0.0) + ending) / 10;
  }
  const double action_term = da / std::exp(best);
  double penalty = best + action_term;
  if (terms) *terms = {best, action_term, options_.clip && penalty > options_.eta};
  if (options_.clip) penalty = std::min(penalty, options_.eta);
  return 1.0 - penalty + ending;
}

}  // namespace itorl::algos
