// core::LinePlot and its axis ticks.

#include <cairo.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/line_plot.h"
#include "tests/test_support.h"

using namespace itorl::core;

namespace {
// The number of dark pixels (r + g + b under 450 of 765: text, a series' line; not the white
// ground or the light grey grid) of a PNG in columns [x0, x1) and rows [y0, y1) from the top.
int dark_pixels(const std::string& png, int x0, int x1, int y0, int y1) {
  cairo_surface_t* s = cairo_image_surface_create_from_png(png.c_str());
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) {
    ADD_FAILURE() << "cannot read " << png;
    cairo_surface_destroy(s);
    return -1;
  }
  const unsigned char* data = cairo_image_surface_get_data(s);
  const int stride = cairo_image_surface_get_stride(s);
  int n = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      const uint32_t p = *reinterpret_cast<const uint32_t*>(data + y * stride + 4 * x);
      n += static_cast<int>((p >> 16) & 255) + static_cast<int>((p >> 8) & 255) +
               static_cast<int>(p & 255) <
           450;
    }
  cairo_surface_destroy(s);
  return n;
}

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

TEST(LinePlot, ATitleLongerThanThePictureIsShrunkToFitNotCutAtTheRightEdge) {
  itorl::testing::TempDir dir;
  // A title as long as a run path with its description: at 14 px it is about twice the width.
  const std::string title(110, 'M');
  LinePlot plot(title, "x", "success");
  plot.add("a", {0, 1}, {0.2, 0.4}, series_color(0));
  plot.set_y_range(0, 1);
  plot.save(dir.file("t.png"), 720, 440);
  // The title's row (the top 40 px; the legend starts lower) is blank in the last 8 columns,
  // and drawn further left.
  EXPECT_EQ(dark_pixels(dir.file("t.png"), 712, 720, 0, 40), 0);
  EXPECT_GT(dark_pixels(dir.file("t.png"), 80, 400, 0, 40), 0);
}

// The legend's column widens for a long label ("new_map (± standard error)" of the offset
// sweep was cut at the picture's edge), and a label longer than its widest is drawn smaller.
TEST(LinePlot, ALegendLabelLongerThanItsColumnIsNotCutAtTheRightEdge) {
  itorl::testing::TempDir dir;
  int k = 0;
  for (const std::string& label :
       {std::string("new_map (± standard error)"), std::string(80, 'M')}) {
    LinePlot plot("t", "x", "success");
    plot.add(label, {0, 1}, {0.2, 0.4}, series_color(0));
    plot.set_y_range(0, 1);
    const std::string png = dir.file("l" + std::to_string(k++) + ".png");
    plot.save(png, 720, 440);
    // The first legend row (about 50 px from the top) is blank in the last 4 columns, and the
    // label reaches up to them: it ends 4 px from the edge, where the widened column ends.
    EXPECT_EQ(dark_pixels(png, 716, 720, 38, 64), 0) << label;
    EXPECT_GT(dark_pixels(png, 690, 716, 38, 64), 0) << label;
  }
}

TEST(LinePlot, ErrorBarsSpanEachPointsValuePlusMinusItsError) {
  itorl::testing::TempDir dir;
  // x 0..2 over pixels 70..570 puts x = 1 at column 320; y 0..1 over rows 390..40 from the top
  // puts y = 0.7 at row 145. The point is at 0.5 with an error of 0.25, so its bar covers 0.7.
  const auto draw = [&](const std::string& name, std::vector<double> error) {
    LinePlot plot("t", "x", "success");
    plot.add("a", {0, 1, 2}, {0.1, 0.5, 0.1}, series_color(0), std::move(error));
    plot.set_y_range(0, 1);
    plot.save(dir.file(name), 720, 440);
    return dir.file(name);
  };
  EXPECT_GT(dark_pixels(draw("bars.png", {0, 0.25, 0}), 316, 325, 144, 147), 0);
  EXPECT_EQ(dark_pixels(draw("none.png", {}), 316, 325, 144, 147), 0);
  // Above the bar's end (y = 0.8, row 110) nothing is drawn.
  EXPECT_EQ(dark_pixels(dir.file("bars.png"), 316, 325, 100, 103), 0);
  LinePlot bad("t", "x", "y");
  EXPECT_THROW(bad.add("a", {0, 1}, {0, 1}, series_color(0), {0.1}), Error);  // one error, two y
  EXPECT_THROW(bad.add("a", {0, 1}, {0, 1}, series_color(0), {0.1, -1}), Error);
}
