#include <cairo.h>
#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/canvas.h"
#include "core/error.h"
#include "tests/test_support.h"

using namespace itorl::core;

namespace {
// The (r, g, b) bytes of pixel (x, y) of a PNG.
std::array<int, 3> pixel(const std::string& png, int x, int y) {
  cairo_surface_t* s = cairo_image_surface_create_from_png(png.c_str());
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) {
    ADD_FAILURE() << "cannot read " << png;
    cairo_surface_destroy(s);
    return {-1, -1, -1};
  }
  const unsigned char* data = cairo_image_surface_get_data(s);
  const int stride = cairo_image_surface_get_stride(s);
  const uint32_t p = *reinterpret_cast<const uint32_t*>(data + y * stride + 4 * x);
  cairo_surface_destroy(s);
  return {static_cast<int>((p >> 16) & 255), static_cast<int>((p >> 8) & 255),
          static_cast<int>(p & 255)};
}
}  // namespace

TEST(Canvas, DrawsInWorldCoordinatesWithYUp) {
  itorl::testing::TempDir dir;
  Canvas c(100, 100, {0, 0, 10, 10});
  c.clear(colors::kWhite);
  c.rect({0, 0, 5, 5}, {1, 0, 0, 1});  // lower-left quarter, red
  c.circle({7.5, 7.5}, 5, {0, 0, 1, 1});
  const std::string png = dir.file("a.png");
  c.save(png);
  EXPECT_EQ(pixel(png, 25, 75), (std::array<int, 3>{255, 0, 0}));
  EXPECT_EQ(pixel(png, 75, 25), (std::array<int, 3>{0, 0, 255}));
  EXPECT_EQ(pixel(png, 25, 25), (std::array<int, 3>{255, 255, 255}));
}

TEST(Canvas, RgbIsThePngsPixelsRowByRow) {
  itorl::testing::TempDir dir;
  Canvas c(60, 40, {0, 0, 6, 4});
  c.rect({0, 0, 3, 2}, {1, 0, 0, 1});       // lower-left, red
  c.rect({3, 2, 6, 4}, {0, 0.5, 0.25, 1});  // upper-right
  const std::vector<uint8_t> rgb = c.rgb();
  ASSERT_EQ(rgb.size(), 60u * 40u * 3u);
  const std::string png = dir.file("a.png");
  c.save(png);
  for (const auto& [x, y] : std::vector<std::pair<int, int>>{{10, 30}, {50, 10}}) {
    const size_t at = (static_cast<size_t>(y) * 60 + static_cast<size_t>(x)) * 3;
    EXPECT_EQ((std::array<int, 3>{rgb[at], rgb[at + 1], rgb[at + 2]}), pixel(png, x, y))
        << x << ", " << y;
  }
  EXPECT_EQ(rgb[(30 * 60 + 10) * 3], 255) << "red at the lower left, y up";
  EXPECT_EQ(rgb[(10 * 60 + 10) * 3 + 1], 255) << "nothing drawn: white";
}

TEST(Canvas, WritesSvgAndRefusesUnknownFormats) {
  itorl::testing::TempDir dir;
  Canvas c(64, 64, {-1, -1, 1, 1});
  c.line({-1, -1}, {1, 1}, colors::kBlack, 2, true);
  c.text({-0.9, 0.8}, "hello", 10);
  c.save(dir.file("a.svg"));
  const std::string svg = read_file(dir.file("a.svg"));
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_THROW(c.save(dir.file("a.jpg")), Error);
  EXPECT_EQ(itorl::testing::count_files(dir.path()), 1);
}

TEST(Canvas, HeatmapSpansViridisFromMinToMax) {
  itorl::testing::TempDir dir;
  Canvas c(20, 10, {0, 0, 2, 1});
  MatrixRF m(1, 2);
  m << 0.0f, 1.0f;
  c.heatmap(m, {0, 0, 2, 1});
  c.save(dir.file("h.png"));
  const auto lo = pixel(dir.file("h.png"), 5, 5), hi = pixel(dir.file("h.png"), 15, 5);
  EXPECT_GT(lo[2], lo[1]);  // dark purple: more blue than green
  EXPECT_GT(hi[0], 200);    // yellow
  EXPECT_GT(hi[1], 200);
}

// A PNG picture drawn into a box keeps its aspect, centred: a 40 × 20 red panel in a 100 × 100
// box fills 100 × 50 of it, the band between rows 25 and 75; png_size reads a picture's size.
TEST(Canvas, AnImageFitsItsBoxKeepingItsAspectAndPngSizeReadsIt) {
  itorl::testing::TempDir dir;
  Canvas panel(40, 20, {0, 0, 40, 20});
  panel.clear({1, 0, 0, 1});
  const std::string small = dir.file("panel.png");
  panel.save(small);
  EXPECT_EQ(png_size(small).x, 40);
  EXPECT_EQ(png_size(small).y, 20);
  Canvas c(100, 100, {0, 0, 100, 100});
  c.clear(colors::kWhite);
  c.image(small, {0, 0, 100, 100});
  const std::string png = dir.file("grid.png");
  c.save(png);
  EXPECT_EQ(pixel(png, 50, 50), (std::array<int, 3>{255, 0, 0}));
  EXPECT_EQ(pixel(png, 50, 30), (std::array<int, 3>{255, 0, 0}));
  EXPECT_EQ(pixel(png, 50, 10), (std::array<int, 3>{255, 255, 255}));  // above the band
  EXPECT_EQ(pixel(png, 50, 90), (std::array<int, 3>{255, 255, 255}));  // below it
  EXPECT_THROW(c.image(dir.file("missing.png"), {0, 0, 1, 1}), Error);
  EXPECT_THROW(png_size(dir.file("missing.png")), Error);
}
