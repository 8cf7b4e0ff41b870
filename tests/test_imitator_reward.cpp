#include <gtest/gtest.h>

#include <cmath>

#include "algos/imitator_reward.h"
#include "core/error.h"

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

TEST(ImitatorReward, TheReferenceVariantMatchesHandComputedValues) {
  algos::RewardOptions o;
  o.variant = "reference";
  const algos::ImitatorReward r(o);
  const core::Demo d = line();  // T = 2 pairs
  const float on[2] = {0, 0}, a_same[2] = {1, 0};
  EXPECT_DOUBLE_EQ(r(d, on, a_same, 0.0), 0.1);  // (1 - 0) / 10 on the demo
  // Unsquared distances: nearest pair (1, 0), d_s = 0.5, d_a = √2; success at the end pays
  // 20 · progress (pair 1 of 2: 1.0) and 100.
  const float near[2] = {1, 0.5f}, a[2] = {1, 0};
  const double penalty = 0.5 + std::sqrt(2.0) / std::exp(0.5);
  EXPECT_NEAR(r(d, near, a, 1.0, true), (1 - penalty + 20 + 100) / 10, 1e-6);
  EXPECT_NEAR(r(d, near, a, 0.0, false), (1 - penalty) / 10, 1e-6);  // no bonus before the end
  // A time limit at the first pair: progress 1/2, no ending reward.
  EXPECT_DOUBLE_EQ(r(d, on, a_same, 0.0, true), (1 + 10.0) / 10);
  // Death far from the demo: the penalty clipped at η = 2, progress cut to 0, G = -20.
  const float far[2] = {5, 5};
  EXPECT_DOUBLE_EQ(r(d, far, a, -1.0, true), (1 - 2.0 - 20) / 10);
  o.reference_death = -2;  // the reference config's value
  EXPECT_DOUBLE_EQ(algos::ImitatorReward(o)(d, far, a, -1.0, true), (1 - 2.0 - 2) / 10);
  o.itor = false;  // the ending reward alone, scaled as the reference scales it
  EXPECT_DOUBLE_EQ(algos::ImitatorReward(o)(d, far, a, 1.0, true), 10.0);
}

TEST(ImitatorReward, AnUnknownVariantIsRefusedNamingTheKey) {
  algos::RewardOptions o;
  o.variant = "bound";
  try {
    algos::ImitatorReward r(o);
    FAIL() << "accepted variant \"bound\"";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("reward.variant"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("reference"), std::string::npos) << e.what();
  }
}

TEST(ImitatorReward, AFeatureScaleMeasuresTheStateDistanceInAFinerUnit) {
  algos::RewardOptions o;
  o.feature_scale = 2;  // half the env's unit: d_s doubles, d_s² quadruples
  const algos::ImitatorReward r(o);
  const core::Demo d = line();
  // Nearest pair (1, 0) as unscaled: d_s² = 4 · 0.25 = 1, d_a² = 2 damped by e^1.
  const float near[2] = {1, 0.5f}, a[2] = {1, 0};
  EXPECT_NEAR(r(d, near, a, 0.0), 1 - (1.0 + 2 / std::exp(1.0)), 1e-6);
  // On the demo nothing changes; a little off it the clip η = 2 comes sooner.
  const float on[2] = {0, 0}, a_same[2] = {1, 0}, off[2] = {1, 0.75f};
  EXPECT_DOUBLE_EQ(r(d, on, a_same, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(r(d, off, a, 0.0), 1 - 2.0);  // 4 · 0.5625 = 2.25 > η
  o.variant = "reference";                       // unsquared: d_s = 2 · 0.5 = 1
  EXPECT_NEAR(algos::ImitatorReward(o)(d, near, a, 0.0),
              (1 - (1.0 + std::sqrt(2.0) / std::exp(1.0))) / 10, 1e-6);
  for (double bad : {0.0, -1.0, std::nan("")}) {
    o.feature_scale = bad;
    EXPECT_THROW(
        {
          try {
            algos::ImitatorReward{o};
          } catch (const core::Error& e) {
            EXPECT_NE(std::string(e.what()).find("reward.feature_scale"), std::string::npos);
            throw;
          }
        },
        core::Error);
  }
}

// The terms a training's metrics report: the state and action parts of the penalty before the
// clip, and whether the clip bound (variant "paper" squared, "reference" unsquared).
TEST(ImitatorReward, TermsAreThePenaltysTwoPartsAndSayWhenTheClipBinds) {
  const core::Demo d = line();
  const float near[2] = {1, 0.5f}, a[2] = {1, 0}, far[2] = {5, 5};
  algos::RewardTerms t;
  const algos::ImitatorReward paper({});
  paper(d, near, a, 0.0, false, &t);
  EXPECT_DOUBLE_EQ(t.state, 0.25);
  EXPECT_NEAR(t.action, 2 / std::exp(0.25), 1e-12);
  EXPECT_FALSE(t.clipped);
  paper(d, far, a, 0.0, false, &t);
  EXPECT_DOUBLE_EQ(t.state, 16 + 25);  // nearest pair (1, 0)
  EXPECT_TRUE(t.clipped);
  algos::RewardOptions o;
  o.variant = "reference";
  const algos::ImitatorReward reference(o);
  reference(d, near, a, 0.0, false, &t);
  EXPECT_DOUBLE_EQ(t.state, 0.5);
  EXPECT_NEAR(t.action, std::sqrt(2.0) / std::exp(0.5), 1e-12);
  EXPECT_FALSE(t.clipped);
  o = {};
  o.clip = false;
  const algos::ImitatorReward unclipped(o);
  unclipped(d, far, a, 0.0, false, &t);
  EXPECT_FALSE(t.clipped) << "without the clip nothing binds";
}
