#include "algos/imitator_reward.h"

#include <cmath>
#include <limits>

namespace itorl::algos {

double ImitatorReward::operator()(const core::Demo& demo, const float* feature, const float* action,
                                  double env_reward) const {
  const double ending = options_.alpha * env_reward;
  if (!options_.itor) return ending;
  const Eigen::Index T = demo.actions.rows(), F = demo.features.cols(), A = demo.actions.cols();
  double best = std::numeric_limits<double>::infinity();
  Eigen::Index nearest = 0;
  for (Eigen::Index t = 0; t < T; ++t) {  // pairs (s_t, a_t): the final state has no action
    double d = 0;
    for (Eigen::Index f = 0; f < F; ++f) {
      const double diff = demo.features(t, f) - feature[f];
      d += diff * diff;
    }
    if (d < best) {
      best = d;
      nearest = t;
    }
  }
  double da = 0;
  for (Eigen::Index i = 0; i < A; ++i) {
    const double diff = demo.actions(nearest, i) - action[i];
    da += diff * diff;
  }
  double penalty = best + da / std::exp(best);
  if (options_.clip) penalty = std::min(penalty, options_.eta);
  return 1.0 - penalty + ending;
}

}  // namespace itorl::algos
