#include "algos/imitator_reward.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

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
  if (!std::isfinite(o.action_weight) || o.action_weight < 0 || o.action_weight > 1e6)
    throw core::Error("", "reward.action_weight",
                      "must be in [0, 1e6], got " + core::format_number(o.action_weight));
  for (size_t i = 0; i < o.feature_weights.size(); ++i)
    if (!std::isfinite(o.feature_weights[i]) || o.feature_weights[i] < 0 ||
        o.feature_weights[i] > 1e6)
      throw core::Error("", "reward.feature_weights",
                        "weight " + std::to_string(i) + " must be in [0, 1e6], got " +
                            core::format_number(o.feature_weights[i]));
  if (!std::isfinite(o.progress) || o.progress < 0 || o.progress > 1e6)
    throw core::Error("", "reward.progress",
                      "must be in [0, 1e6], got " + core::format_number(o.progress));
  if (o.progress > 0 && o.variant != "paper")
    throw core::Error("", "reward.progress",
                      "applies to variant \"paper\" (\"reference\" has its own progress term)");
  if (!o.normalize) {
    const char* set = !o.feature_weights.empty() ? "feature_weights"
                      : o.action_weight != 1.0   ? "action_weight"
                      : !o.sign_actions.empty()  ? "sign_actions"
                                                 : nullptr;
    if (set)
      throw core::Error("", std::string("reward.") + set,
                        "applies to normalised distances only: set reward.normalize true, or "
                        "leave it at its default");
  }
}

RewardScales reward_scales(const RewardOptions& o, const envs::EnvSpec& spec,
                           const std::vector<const core::Demo*>& demos) {
  validate(o);
  const auto F = static_cast<size_t>(spec.feature_dim), A = static_cast<size_t>(spec.action_dim);
  if (!o.feature_weights.empty() && o.feature_weights.size() != F) {
    std::string names;
    for (const auto& n : spec.feature_names) names += (names.empty() ? "" : ", ") + n;
    throw core::Error("", "reward.feature_weights",
                      "expected " + std::to_string(F) + " weights, one per feature of " +
                          spec.name + " (" + names + "), got " +
                          std::to_string(o.feature_weights.size()));
  }
  if (demos.empty()) throw core::Error("", "reward.normalize", "no training demos to scale by");
  // Each feature's std over the training demos' steps (the pairs R_Itor compares against).
  std::vector<double> sum(F, 0.0), sum2(F, 0.0);
  double n = 0;
  for (const core::Demo* d : demos) {
    if (static_cast<size_t>(d->features.cols()) != F)
      throw core::Error("", "reward.normalize",
                        "a demo has " + std::to_string(d->features.cols()) + " features, the env " +
                            std::to_string(F));
    for (Eigen::Index t = 0; t < d->actions.rows(); ++t, ++n)
      for (size_t i = 0; i < F; ++i) {
        const double v = d->features(t, static_cast<Eigen::Index>(i));
        sum[i] += v, sum2[i] += v * v;
      }
  }
  RewardScales s;
  s.feature_std.resize(F);
  for (size_t i = 0; i < F; ++i) {
    const double mean = sum[i] / std::max(n, 1.0);
    s.feature_std[i] = std::sqrt(std::max(0.0, sum2[i] / std::max(n, 1.0) - mean * mean));
  }
  std::vector<double> sorted = s.feature_std;
  std::sort(sorted.begin(), sorted.end());
  const double floor = std::max(kFeatureStdFloor * sorted[F / 2], 1e-6);
  for (double& sd : s.feature_std) sd = std::max(sd, floor);
  // Groups: the name before its first '_'.
  std::map<std::string, int> group_size;
  std::vector<std::string> group(F);
  for (size_t i = 0; i < F; ++i) {
    group[i] = spec.feature_names[i].substr(0, spec.feature_names[i].find('_'));
    ++group_size[group[i]];
  }
  const double k2 = o.feature_scale * o.feature_scale;
  s.feature.resize(F);
  for (size_t i = 0; i < F; ++i) {
    const double w = o.feature_weights.empty() ? 1.0 : o.feature_weights[i];
    s.feature[i] = k2 * w / (group_size[group[i]] * s.feature_std[i] * s.feature_std[i]);
  }
  s.action.assign(A, o.action_weight / static_cast<double>(A));
  s.sign.assign(A, false);
  for (size_t j = 0; j < A; ++j) {
    s.action_mid.push_back((spec.action_low[j] + spec.action_high[j]) / 2);
    s.action_half.push_back((spec.action_high[j] - spec.action_low[j]) / 2);
  }
  for (const int j : o.sign_actions) {
    if (j < 0 || static_cast<size_t>(j) >= A)
      throw core::Error("", "reward.sign_actions",
                        "action index " + std::to_string(j) + " is not one of " + spec.name +
                            "'s " + std::to_string(A) + " (0 to " + std::to_string(A - 1) + ")");
    s.sign[static_cast<size_t>(j)] = true;
  }
  return s;
}

ImitatorReward::ImitatorReward(RewardOptions options)
    : options_(std::move(options)), reference_(options_.variant == "reference") {
  validate(options_);
  if (options_.normalize)
    throw core::Error("", "reward.normalize",
                      "normalised distances need the env's spec and the training demos");
}

ImitatorReward::ImitatorReward(RewardOptions options, const envs::EnvSpec& spec,
                               const std::vector<const core::Demo*>& demos)
    : options_(std::move(options)), reference_(options_.variant == "reference") {
  validate(options_);
  if (options_.normalize) scales_ = reward_scales(options_, spec, demos);
}

Eigen::Index ImitatorReward::nearest(const core::Demo& demo, const float* feature,
                                     double* squared) const {
  if (scales_.feature.empty()) {
    const Eigen::Index k = core::nearest_step(demo, feature, squared);
    *squared *= options_.feature_scale * options_.feature_scale;  // d² in the scaled unit
    return k;
  }
  const Eigen::Index T = demo.actions.rows(), F = demo.features.cols();
  Eigen::Index best_step = 0;
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index t = 0; t < T; ++t) {
    double d = 0;
    for (Eigen::Index i = 0; i < F; ++i) {
      const double diff = demo.features(t, i) - feature[i];
      d += scales_.feature[static_cast<size_t>(i)] * diff * diff;
    }
    if (d < best) best = d, best_step = t;
  }
  *squared = best;
  return best_step;
}

double ImitatorReward::action_distance(const core::Demo& demo, Eigen::Index step,
                                       const float* action) const {
  const Eigen::Index A = demo.actions.cols();
  double da = 0;
  if (scales_.action.empty()) {
    for (Eigen::Index i = 0; i < A; ++i) {
      const double diff = demo.actions(step, i) - action[i];
      da += diff * diff;
    }
    return da;
  }
  for (Eigen::Index i = 0; i < A; ++i) {
    const auto j = static_cast<size_t>(i);
    const auto unit = [&](double a) {
      const double u = (a - scales_.action_mid[j]) / scales_.action_half[j];
      return scales_.sign[j] ? (u > 0 ? 1.0 : -1.0) : u;
    };
    const double diff = unit(demo.actions(step, i)) - unit(action[i]);
    da += scales_.action[j] * diff * diff;
  }
  return da;
}

double ImitatorReward::operator()(const core::Demo& demo, const float* feature, const float* action,
                                  double env_reward, bool ended, RewardTerms* terms) const {
  const double ending = reference_ ? (env_reward > 0   ? 100.0
                                      : env_reward < 0 ? options_.reference_death
                                                       : 0.0)
                                   : options_.alpha * env_reward;
  if (!options_.itor) return reference_ ? ending / 10 : ending;
  const Eigen::Index T = demo.actions.rows();
  double best = 0;
  const Eigen::Index nearest = this->nearest(demo, feature, &best);
  const double da = action_distance(demo, nearest, action);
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
  const bool clipped = options_.clip && penalty > options_.eta;
  if (terms) *terms = {best, action_term, clipped};
  if (options_.clip) penalty = std::min(penalty, options_.eta);
  const double progress = ended && !clipped && options_.progress > 0
                              ? options_.progress * static_cast<double>(nearest + 1) / T
                              : 0.0;
  return 1.0 - penalty + ending + progress;
}

}  // namespace itorl::algos
