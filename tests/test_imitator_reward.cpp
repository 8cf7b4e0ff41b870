#include <gtest/gtest.h>

#include <cmath>

#include "algos/imitator_reward.h"

using namespace itorl;

namespace {
// A demo along x: positions (0,0), (1,0), (2,0), actions (1,0) then (0,1).
core::Demo line() {
  core::Demo d;
  d.features.resize(3, 2);
  d.features << 0, 0, 1, 0, 2, 0;
  d.actions.resize(2, 2);
  d.actions << 1, 0, 0, 1;
  return d;
}
}  // namespace

TEST(ImitatorReward, MatchesHandComputedValues) {
  const algos::ImitatorReward r({});
  const core::Demo d = line();
  const float on[2] = {0, 0}, a_same[2] = {1, 0};
  EXPECT_DOUBLE_EQ(r(d, on, a_same, 0.0), 1.0);  // on the demo, its action: 1
  // Nearest pair (1,0) with action (0,1): d_s² = 0.25, d_a² = 1 + 1 = 2.
  const float near[2] = {1, 0.5f}, a[2] = {1, 0};
  EXPECT_NEAR(r(d, near, a, 0.0), 1 - (0.25 + 2 / std::exp(0.25)), 1e-6);
  // Far away: the penalty is clipped at η = 2.
  const float far[2] = {5, 5};
  EXPECT_DOUBLE_EQ(r(d, far, a, 0.0), 1 - 2.0);
  // The ending reward is scaled by α = 100.
  EXPECT_DOUBLE_EQ(r(d, on, a_same, 1.0), 101.0);
  EXPECT_DOUBLE_EQ(r(d, far, a, -1.0), -1.0 - 100.0);
}

TEST(ImitatorReward, FinalStateHasNoActionAndIsNotAPair) {
  // (2, 0) is the demo's last state; the nearest *pair* is (1, 0).
  const algos::ImitatorReward r({});
  const core::Demo d = line();
  const float at_end[2] = {2, 0}, a[2] = {0, 1};
  EXPECT_NEAR(r(d, at_end, a, 0.0), 1 - std::min(2.0, 1.0 + 0.0 / std::exp(1.0)), 1e-6);
}

TEST(ImitatorReward, AblationFlags) {
  const core::Demo d = line();
  algos::RewardOptions no_itor;
  no_itor.itor = false;
  const float far[2] = {5, 5}, a[2] = {1, 0};
  EXPECT_DOUBLE_EQ(algos::ImitatorReward(no_itor)(d, far, a, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(algos::ImitatorReward(no_itor)(d, far, a, 1.0), 100.0);
  algos::RewardOptions no_clip;
  no_clip.clip = false;
  // Nearest pair (2,0)? no: pairs are (0,0) and (1,0); nearest (1,0), d_s² = 16 + 25 = 41.
  EXPECT_NEAR(algos::ImitatorReward(no_clip)(d, far, a, 0.0), 1 - (41 + 2 / std::exp(41.0)), 1e-9);
}
