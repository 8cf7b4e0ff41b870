// core::LinePlot and its axis ticks.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/line_plot.h"
#include "tests/test_support.h"

using namespace itorl::core;

namespace {
void expect_ticks(const std::vector<double>& got, const std::vector<double>& want) {
  ASSERT_EQ(got.size(), want.size()) << ::testing::PrintToString(got);
  for (size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], 1e-12) << i;
}
}  // namespace

TEST(NiceTicks, AreRoundValuesInsideTheRangeNotTheRangeSplitEvenly) {
  // A suite curve against training minutes: first evaluation at 0.806, budget 15.
  expect_ticks(nice_ticks(0.806, 15), {2, 4, 6, 8, 10, 12, 14});
  expect_ticks(nice_ticks(0, 1), {0, 0.2, 0.4, 0.6, 0.8, 1});
  expect_ticks(nice_ticks(0, 2e6), {0, 5e5, 1e6, 1.5e6, 2e6});
  expect_ticks(nice_ticks(20000, 78000), {20000, 30000, 40000, 50000, 60000, 70000});
  expect_ticks(nice_ticks(-0.3, 0.3, 4), {-0.2, 0, 0.2});
}

TEST(NiceTicks, NeverMoreThanAskedAndZeroIsExactlyZero) {
  for (const double hi : {0.7, 1.0, 3.3, 15.0, 99.0, 1234.5})
    for (const int max_ticks : {3, 5, 7, 10}) {
      const auto t = nice_ticks(-hi / 3, hi, max_ticks);
      EXPECT_LE(static_cast<int>(t.size()), max_ticks) << hi << " " << max_ticks;
      EXPECT_GE(t.size(), max_ticks >= 5 ? 2u : 1u) << hi << " " << max_ticks;
      for (const double v : t) {
        EXPECT_GE(v, -hi / 3 - 1e-9);
        EXPECT_LE(v, hi + 1e-9);
      }
    }
  const auto t = nice_ticks(-0.7, 0.7);
  bool has_zero = false;
  for (const double v : t) has_zero |= (v == 0.0 && !std::signbit(v));
  EXPECT_TRUE(has_zero) << ::testing::PrintToString(t);
}

TEST(NiceTicks, AnEmptyOrNonFiniteRangeIsAnError) {
  EXPECT_THROW(nice_ticks(1, 1), Error);
  EXPECT_THROW(nice_ticks(2, 1), Error);
  EXPECT_THROW(nice_ticks(0, std::numeric_limits<double>::infinity()), Error);
  EXPECT_THROW(nice_ticks(0, std::nan("")), Error);
  EXPECT_THROW(nice_ticks(0, 1, 2), Error);
  EXPECT_THROW(nice_ticks(0, 1, 100000), Error);
  EXPECT_THROW(nice_ticks(-1.7e308, 1.7e308), Error);  // the span overflows
  EXPECT_THROW(nice_ticks(0, 1e-323), Error);          // the span underflows
}

TEST(NiceTicks, ARangeAFewUlpsWideIsRefusedRatherThanLoopingForever) {
  // Once a bug: the multiples were counted in doubles, and at |lo / step| >= 2^53, ++k == k.
  EXPECT_THROW(nice_ticks(1.0, std::nextafter(1.0, 2.0)), Error);
  EXPECT_THROW(nice_ticks(-1.0, std::nextafter(-1.0, 0.0)), Error);
  EXPECT_THROW(nice_ticks(0.1, std::nextafter(0.1, 1.0)), Error);
  // Narrow but resolvable ranges still get round ticks.
  expect_ticks(nice_ticks(1.0, 1.0 + 1e-6, 3), {1.0, 1.0 + 5e-7, 1.0 + 1e-6});
}

TEST(LinePlot, SavesAPngAndRefusesAPlotWithoutAFinitePoint) {
  itorl::testing::TempDir dir;
  LinePlot plot("t", "minutes", "success");
  plot.add("a", {0.806, 5, 15}, {0.1, 0.4, 0.9}, series_color(0));
  plot.add("b", {1, 2}, {std::nan(""), 0.5}, series_color(1));
  plot.set_y_range(0, 1);
  plot.save(dir.file("p.png"));
  EXPECT_GT(itorl::testing::count_files(dir.path()), 0);
  EXPECT_THROW(plot.add("c", {1, 2}, {1}, series_color(2)), Error);

  LinePlot empty("t", "x", "y");
  empty.add("a", {1}, {std::nan("")}, series_color(0));
  EXPECT_THROW(empty.save(dir.file("e.png")), Error);
  EXPECT_EQ(itorl::testing::count_files(dir.path()), 1);  // only p.png
  EXPECT_THROW(empty.set_y_range(0, std::nan("")), Error);
  EXPECT_THROW(empty.set_y_range(1, 1), Error);
}

TEST(LinePlot, ASinglePointOrAFlatCurveIsDrawnOnAWidenedRange) {
  itorl::testing::TempDir dir;
  LinePlot one("t", "x", "y");
  one.add("a", {15}, {0.5}, series_color(0));
  one.save(dir.file("one.png"));
  LinePlot far("t", "x", "y");
  far.add("a", {1e17, 1e17}, {3, 3}, series_color(0));  // x1 = x0 + 1 would change nothing
  far.save(dir.file("far.svg"));
  EXPECT_EQ(itorl::testing::count_files(dir.path()), 2);
}

TEST(LogTicks, AreOneTwoFiveTimesPowersOfTenOrTheDataWhenFewerFit) {
  expect_ticks(log_ticks(12, 2160), {20, 50, 100, 200, 500, 1000, 2000});
  expect_ticks(log_ticks(3, 300000), {10, 100, 1000, 10000, 100000});  // 1-2-5 would be 15
  expect_ticks(log_ticks(12, 40, {24, 12, 24}), {12, 24});
  expect_ticks(log_ticks(0.05, 0.2), {0.05, 0.1, 0.2});
  EXPECT_THROW(log_ticks(0, 10), Error);
  EXPECT_THROW(log_ticks(10, 1), Error);
}

TEST(LinePlot, ALogXAxisLeavesOutPointsAtOrBelowZero) {
  itorl::testing::TempDir dir;
  LinePlot plot("t", "demos", "success");
  plot.add("a", {0, 60, 240, 960, 2160}, {0.9, 0.2, 0.3, 0.4, 0.5}, series_color(0));
  plot.set_log_x(true);
  plot.save(dir.file("log.png"));
  LinePlot none("t", "demos", "success");
  none.add("a", {-1, 0}, {0.2, 0.3}, series_color(0));
  none.set_log_x(true);
  EXPECT_THROW(none.save(dir.file("none.png")), Error);
  EXPECT_EQ(itorl::testing::count_files(dir.path()), 1);
}
