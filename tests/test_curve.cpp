#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/curve.h"
#include "core/error.h"

using namespace itorl::core;

TEST(MeanCurve, InterpolatesEachRunAtEveryMeasuredXInTheSharedRange) {
  // Two seeds evaluated at different times: 0..10 and 1..9 (as the suite's runs are).
  const Curve a{{0, 4, 10}, {0.0, 0.4, 1.0}};
  const Curve b{{1, 5, 9}, {0.2, 0.6, 0.6}};
  const Curve m = mean_curve({a, b});
  // Shared range [1, 9]: x = 1, 4, 5, 9 (a's 0 and 10 lie outside b's range).
  ASSERT_EQ(m.x, (std::vector<double>{1, 4, 5, 9}));
  EXPECT_NEAR(m.y[0], (0.1 + 0.2) / 2, 1e-12);  // a at 1: 0.1
  EXPECT_NEAR(m.y[1], (0.4 + 0.5) / 2, 1e-12);  // b at 4: 0.5
  EXPECT_NEAR(m.y[2], (0.5 + 0.6) / 2, 1e-12);  // a at 5: 0.4 + 1/6 · 0.6
  EXPECT_NEAR(m.y[3], (0.9 + 0.6) / 2, 1e-12);  // a at 9: 0.9
}

TEST(MeanCurve, TheLastPointAveragesEverySeedInsteadOfZigzagging) {
  // Seeds ending at 15.0 and 15.2 minutes: averaging per exact x would give a last point from
  // one seed alone; the mean curve ends at the earlier end, with both seeds in it.
  const Curve a{{5, 10, 15.0}, {0.2, 0.5, 0.9}};
  const Curve b{{5, 10, 15.2}, {0.0, 0.1, 0.1}};
  const Curve m = mean_curve({a, b});
  ASSERT_EQ(m.x.back(), 15.0);
  EXPECT_NEAR(m.y.back(), (0.9 + 0.1) / 2, 1e-12);
  EXPECT_EQ(m.x.size(), 3u);
}

TEST(MeanCurve, DropsNonFinitePointsSortsAndIgnoresEmptyRuns) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Curve a{{10, 0, 5}, {1.0, 0.0, nan}};  // unsorted, one NaN
  const Curve empty{{1, 2}, {nan, nan}};
  const Curve m = mean_curve({a, empty});
  EXPECT_EQ(m.x, (std::vector<double>{0, 10}));
  EXPECT_EQ(m.y, (std::vector<double>{0.0, 1.0}));
}

TEST(MeanCurve, RunsThatNeverOverlapGiveNothingRatherThanExtrapolating) {
  EXPECT_TRUE(mean_curve({Curve{{0, 1}, {0, 1}}, Curve{{2, 3}, {0, 1}}}).x.empty());
  EXPECT_TRUE(mean_curve({}).x.empty());
}

TEST(MeanCurve, MismatchedLengthsAreAnError) {
  EXPECT_THROW(mean_curve({Curve{{0, 1}, {0}}}), Error);
}
