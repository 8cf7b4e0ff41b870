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

namespace {
// normalize's fixture: features (a_x, a_y, fingers) in two groups, "a" and "fingers"; action 0
// a torque in [-2, 2], action 1 a gripper in [-1, 1] that acts by its sign.
envs::EnvSpec two_group_spec() {
  envs::EnvSpec s;
  s.name = "test/normalize";
  s.observation_dim = 3, s.action_dim = 2, s.feature_dim = 3;
  s.feature_names = {"a_x", "a_y", "fingers"};
  s.action_low = {-2, -1};
  s.action_high = {2, 1};
  return s;
}
// Two pairs: features (0, 0, 0) and (2, 0, 1) (the last state (4, 0, 0) has no action and is
// not measured): σ = (1, 0 → floored, 0.5); actions (2, 1) then (0, -1).
core::Demo two_pairs() {
  core::Demo d;
  d.features.resize(3, 3);
  d.features << 0, 0, 0, 2, 0, 1, 4, 0, 0;
  d.actions.resize(2, 2);
  d.actions << 2, 1, 0, -1;
  return d;
}
}  // namespace

TEST(ImitatorReward, NormalizedDistancesAreInEachFeaturesStdAndEachActionsHalfRange) {
  const core::Demo d = two_pairs();
  algos::RewardOptions o;
  o.normalize = true;
  o.sign_actions = {1};
  o.eta = 10;  // no clip in the way of the values
  const algos::ImitatorReward r(o, two_group_spec(), {&d});
  // σ = (1, 0.05, 0.5): a_y's 0 is floored at 0.1 × the median std 0.5. Group "a" has two
  // features (each weighs 1/2), "fingers" one.
  const algos::RewardScales& s = r.scales();
  ASSERT_EQ(s.feature.size(), 3u);
  EXPECT_NEAR(s.feature_std[1], 0.05, 1e-12);
  EXPECT_NEAR(s.feature[0], 0.5, 1e-12);
  EXPECT_NEAR(s.feature[1], 1 / (2 * 0.05 * 0.05), 1e-9);
  EXPECT_NEAR(s.feature[2], 4, 1e-12);
  // On pair 1 (its state, d_s² = 0): the action (1, 0.3) is u = (0.5, +1) against the
  // demo's (0, -1): d_a² = (0.25 + 4) / 2.
  const float at1[3] = {2, 0, 1}, a[2] = {1, 0.3f};
  algos::RewardTerms t;
  EXPECT_NEAR(r(d, at1, a, 0.0, false, &t), 1 - 2.125, 1e-6);
  EXPECT_DOUBLE_EQ(t.state, 0);
  // The gripper's magnitude does nothing: 0.9 costs what 0.3 does; its sign is what counts.
  const float a_harder[2] = {1, 0.9f}, a_opened[2] = {1, -0.5f};
  EXPECT_NEAR(r(d, at1, a_harder, 0.0), 1 - 2.125, 1e-6);
  EXPECT_NEAR(r(d, at1, a_opened, 0.0), 1 - 0.125, 1e-6);
  // Off the demo by 0.1 in a_y (2 of its σ), the nearest pair found in the same metric:
  // pair 0 is 0.5 · 4 + 200 · 0.01 + 4 · 1 = 8 away, pair 1 200 · 0.01 = 2.
  const float off[3] = {2, 0.1f, 1};
  const float a_demo[2] = {0, -1};
  EXPECT_NEAR(r(d, off, a_demo, 0.0, false, &t), 1 - 2.0, 1e-5);
  EXPECT_NEAR(t.state, 2.0, 1e-5);
  EXPECT_NEAR(t.action, 0.0, 1e-12);
  // Weights: a_y weighed 0 leaves the state on the demo; feature_scale still multiplies.
  o.feature_weights = {1, 0, 1};
  o.feature_scale = 2;
  const algos::ImitatorReward weighted(o, two_group_spec(), {&d});
  EXPECT_NEAR(weighted(d, off, a_demo, 0.0), 1.0, 1e-6);
  const float off_x[3] = {2.5f, 0, 1};  // 0.5 · 0.25 · 4 = 0.5
  EXPECT_NEAR(weighted(d, off_x, a_demo, 0.0, false, &t), 1 - 0.5, 1e-6);
  o.action_weight = 0;  // the action term weighed 0
  EXPECT_NEAR(algos::ImitatorReward(o, two_group_spec(), {&d})(d, at1, a, 0.0), 1.0, 1e-6);
}

TEST(ImitatorReward, NormalizeWithoutItsDemosOrWithBadWeightsIsRefusedNamingTheKey) {
  const core::Demo d = two_pairs();
  const auto refused = [&](const algos::RewardOptions& o, const std::string& key,
                           const std::string& says, bool with_spec = true) {
    try {
      if (with_spec)
        algos::ImitatorReward(o, two_group_spec(), {&d});
      else
        algos::ImitatorReward{o};
      ADD_FAILURE() << "accepted " << key;
    } catch (const core::Error& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  algos::RewardOptions o;
  o.normalize = true;
  refused(o, "reward.normalize", "spec", false);
  o.feature_weights = {1, 1};
  refused(o, "reward.feature_weights", "expected 3 weights, one per feature");
  o.feature_weights = {1, -1, 1};
  refused(o, "reward.feature_weights", "[0, 1e6]");
  o.feature_weights = {};
  o.sign_actions = {2};
  refused(o, "reward.sign_actions", "index 2");
  algos::RewardOptions plain;  // the weights mean nothing without normalize
  plain.sign_actions = {1};
  refused(plain, "reward.sign_actions", "reward.normalize true");
  plain = {};
  plain.action_weight = 2;
  refused(plain, "reward.action_weight", "reward.normalize true");
  // Without normalize the spec changes nothing: the env's own units, as before.
  const algos::ImitatorReward raw(algos::RewardOptions{}, two_group_spec(), {&d});
  EXPECT_TRUE(raw.scales().feature.empty());
  const float at1[3] = {2, 0, 1}, a[2] = {1, 0.3f};
  EXPECT_NEAR(raw(d, at1, a, 0.0), 1 - std::min(2.0, 1.0 + 1.69), 1e-6);
}

// The reference's robot progress term: paid once, at the step that ends the episode, in
// proportion to how far along the demo the nearest pair is; nothing beyond the clip.
TEST(ImitatorReward, TheProgressTermPaysHowFarAlongTheDemoTheEpisodeEnded) {
  const core::Demo d = line();  // T = 2 pairs
  algos::RewardOptions o;
  o.progress = 20;
  const algos::ImitatorReward r(o);
  const float first[2] = {0, 0}, second[2] = {1, 0}, a0[2] = {1, 0}, a1[2] = {0, 1};
  EXPECT_DOUBLE_EQ(r(d, first, a0, 0.0, false), 1.0);         // not the end: Eq. 1 alone
  EXPECT_DOUBLE_EQ(r(d, first, a0, 0.0, true), 1.0 + 10.0);   // ended on pair 0 of 2
  EXPECT_DOUBLE_EQ(r(d, second, a1, 1.0, true), 101.0 + 20);  // on the last pair, succeeded
  const float far[2] = {5, 5};
  EXPECT_DOUBLE_EQ(r(d, far, a0, 0.0, true), 1 - 2.0);  // beyond η: no progress
  o.variant = "reference";
  EXPECT_THROW(algos::ImitatorReward{o}, core::Error);
  o.variant = "paper";
  o.progress = -1;
  EXPECT_THROW(algos::ImitatorReward{o}, core::Error);
}
