#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "algos/demo_sampler.h"
#include "core/error.h"

using namespace itorl;

namespace {
std::vector<double> frequencies(const algos::DemoSampler& s, int draws, uint64_t seed) {
  core::Rng rng(seed);
  std::vector<double> f(static_cast<size_t>(s.demos()), 0.0);
  for (int i = 0; i < draws; ++i) f[static_cast<size_t>(s.draw(rng))] += 1.0 / draws;
  return f;
}
}  // namespace

TEST(DemoSampler, UniformDrawsAreTheOnesTheCollectorAlwaysDrew) {
  algos::DemoSampler s(7, 0.0, 100);
  s.record(3, false);  // kept nowhere: uniform draws do not weigh
  core::Rng a(11), b(11);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(s.draw(a), static_cast<int>(b.below(7)));
  EXPECT_EQ(s.failure_rate(3), 1.0);
  EXPECT_TRUE(s.outcomes(3).empty());
}

TEST(DemoSampler, WeightedDrawsFollowEachDemosFailureRateAndUntriedDemosCountAsFailing) {
  algos::DemoSampler s(4, 1.0, 100);
  for (int i = 0; i < 10; ++i) {
    s.record(0, true);        // rate 0
    s.record(1, false);       // rate 1
    s.record(2, i % 2 == 0);  // rate 0.5
  }                           // demo 3 untried: rate 1
  EXPECT_DOUBLE_EQ(s.failure_rate(0), 0.0);
  EXPECT_DOUBLE_EQ(s.failure_rate(2), 0.5);
  EXPECT_DOUBLE_EQ(s.failure_rate(3), 1.0);
  const auto f = frequencies(s, 20000, 5);
  EXPECT_EQ(f[0], 0.0);
  EXPECT_NEAR(f[1], 0.4, 0.015);
  EXPECT_NEAR(f[2], 0.2, 0.015);
  EXPECT_NEAR(f[3], 0.4, 0.015);
}

TEST(DemoSampler, TheRestOfTheDrawsAreUniform) {
  algos::DemoSampler s(4, 0.9, 100);
  for (int i = 0; i < 10; ++i) s.record(0, true);
  const auto f = frequencies(s, 40000, 6);
  EXPECT_NEAR(f[0], 0.1 / 4, 0.004);  // only the uniform tenth reaches it
  EXPECT_NEAR(f[1], 0.9 / 3 + 0.1 / 4, 0.01);
}

TEST(DemoSampler, TheRateIsOverTheLastWindowEpisodesAndAllSucceedingIsUniform) {
  algos::DemoSampler s(2, 1.0, 3);
  for (bool success : {false, false, true, true, true}) s.record(0, success);
  EXPECT_EQ(s.outcomes(0), (std::vector<uint8_t>{0, 0, 0}));
  EXPECT_DOUBLE_EQ(s.failure_rate(0), 0.0);
  s.record(1, true);
  const auto f = frequencies(s, 20000, 7);  // nothing fails: uniform
  EXPECT_NEAR(f[0], 0.5, 0.015);
  s.record(1, false);
  EXPECT_DOUBLE_EQ(s.failure_rate(1), 0.5);
}

TEST(DemoSampler, BadOptionsAndBadOutcomesAreRefusedNamingTheKey) {
  const auto message = [](auto&& make) {
    try {
      make();
    } catch (const core::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([] { algos::DemoSampler(3, 1.5, 100); }).find("train.failure_weighted"),
            std::string::npos);
  EXPECT_NE(message([] { algos::DemoSampler(3, 0.9, 0); }).find("train.failure_window"),
            std::string::npos);
  algos::DemoSampler s(3, 0.9, 2);
  EXPECT_NE(message([&] {
              s.set_outcomes(0, {1, 0, 1});
            }).find("train.failure_window"),
            std::string::npos);
  EXPECT_NE(message([&] { s.set_outcomes(0, {2}); }).find("0 (succeeded) or 1"), std::string::npos);
  s.set_outcomes(1, {1, 0});
  EXPECT_DOUBLE_EQ(s.failure_rate(1), 0.5);
}
