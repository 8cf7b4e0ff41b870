#include "envs/env.h"

namespace itorl::envs {

bool EnvSpec::unit_actions() const {
  for (size_t i = 0; i < action_low.size(); ++i)
    if (action_low[i] != -1.0 || action_high[i] != 1.0) return false;
  return action_low.size() == action_high.size();
}

void EnvSpec::to_bounds(float* action) const {
  for (size_t i = 0; i < action_low.size(); ++i) {
    const double centre = (action_high[i] + action_low[i]) / 2;
    const double half = (action_high[i] - action_low[i]) / 2;
    action[i] = static_cast<float>(centre + half * static_cast<double>(action[i]));
  }
}

void EnvSpec::from_bounds(float* action) const {
  for (size_t i = 0; i < action_low.size(); ++i) {
    const double centre = (action_high[i] + action_low[i]) / 2;
    const double half = (action_high[i] - action_low[i]) / 2;
    action[i] = static_cast<float>((static_cast<double>(action[i]) - centre) / half);
  }
}

}  // namespace itorl::envs
