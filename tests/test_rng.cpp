#include <gtest/gtest.h>

#include <cmath>

#include "core/rng.h"

using itorl::core::Rng;

TEST(Rng, SameSeedSameSequence) {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.next();
    EXPECT_EQ(x, b.next());
    differs = differs || x != c.next();
  }
  EXPECT_TRUE(differs);
}

TEST(Rng, SplitDependsOnSeedNotOnDraws) {
  Rng a(7), b(7);
  for (int i = 0; i < 10; ++i) a.next();
  Rng sa = a.split(3), sb = b.split(3), other = b.split(4);
  EXPECT_EQ(sa.next(), sb.next());
  EXPECT_NE(sb.next(), other.next());
}

TEST(Rng, StateRoundTripContinuesExactly) {
  Rng a(11);
  a.uniform();
  const auto state = a.state();
  const double expected = a.normal();
  Rng b(0);
  b.set_state(state);
  EXPECT_EQ(b.normal(), expected);
  EXPECT_EQ(b.key(), 11u);
}

TEST(Rng, DistributionsHaveTheirMoments) {
  Rng r(1);
  const int n = 200000;
  double sum = 0, sq = 0, usum = 0;
  int hits = 0;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    sum += x;
    sq += x * x;
    const double u = r.uniform(2.0, 4.0);
    ASSERT_GE(u, 2.0);
    ASSERT_LT(u, 4.0);
    usum += u;
    hits += r.bernoulli(0.1);
    ASSERT_LT(r.below(7), 7u);
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sq / n, 1.0, 0.02);
  EXPECT_NEAR(usum / n, 3.0, 0.01);
  EXPECT_NEAR(hits / static_cast<double>(n), 0.1, 0.005);
}

TEST(Rng, ShuffleIsAPermutation) {
  Rng r(5);
  std::vector<int> v{0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  r.shuffle(v);
  std::vector<int> sorted = v;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < 10; ++i) EXPECT_EQ(sorted[static_cast<size_t>(i)], i);
}
