#pragma once
// core::Canvas: 2-D drawing in world coordinates over cairo, saved as PNG or SVG.
//
// Drawing is recorded (a cairo recording surface) and replayed at save(), so one canvas can be
// written in either format. World coordinates have y pointing up; sizes given in "px" are in
// output pixels, whatever the world's scale.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/demo.h"

typedef struct _cairo cairo_t;
typedef struct _cairo_surface cairo_surface_t;

namespace itorl::core {

struct Color {
  double r = 0, g = 0, b = 0, a = 1;
};
namespace colors {
inline constexpr Color kBlack{0, 0, 0, 1};
inline constexpr Color kWhite{1, 1, 1, 1};
inline constexpr Color kGray{0.55, 0.55, 0.55, 1};
inline constexpr Color kRed{0.85, 0.1, 0.1, 1};
inline constexpr Color kBlue{0.1, 0.25, 0.9, 1};
inline constexpr Color kGreen{0.1, 0.7, 0.2, 1};
inline constexpr Color kBrown{0.55, 0.33, 0.15, 1};
}  // namespace colors

struct Point {
  double x = 0, y = 0;
};

/// An axis-aligned rectangle of the world, [x0, x1] × [y0, y1].
struct Box {
  double x0 = 0, y0 = 0, x1 = 1, y1 = 1;
};

/// A drawing of `world` onto width × height pixels (aspect kept, centred). Not thread-safe.
class Canvas {
 public:
  Canvas(int width, int height, Box world);
  ~Canvas();
  Canvas(const Canvas&) = delete;
  Canvas& operator=(const Canvas&) = delete;

  int width() const { return width_; }
  int height() const { return height_; }
  /// Fills the whole canvas.
  void clear(Color color = colors::kWhite);
  /// A line of `width_px` pixels; dashed lines alternate 4 px dashes and gaps.
  void line(Point a, Point b, Color color, double width_px = 1.0, bool dashed = false);
  /// A polyline through `points`.
  void polyline(const std::vector<Point>& points, Color color, double width_px = 1.0,
                bool dashed = false);
  /// A filled disc of radius `radius_px` pixels.
  void circle(Point centre, double radius_px, Color fill);
  /// A filled polygon (world coordinates), outlined when outline.a > 0.
  void polygon(const std::vector<Point>& corners, Color fill, Color outline = {0, 0, 0, 0});
  /// A filled rectangle of the world.
  void rect(Box box, Color fill, Color outline = {0, 0, 0, 0});
  /// Text whose lower-left corner is at `at`, `size_px` pixels high.
  void text(Point at, const std::string& text, double size_px = 12, Color color = colors::kBlack);
  /// The width in pixels of `text` drawn `size_px` high.
  double text_width(const std::string& text, double size_px) const;
  /// `size_px`, or the smaller size at which `text` is at most `max_width_px` wide.
  double fitted_size(const std::string& text, double size_px, double max_width_px) const;
  /// text() at fitted_size(): a title never cut off by a narrow picture.
  void text_fitted(Point at, const std::string& text, double size_px, double max_width_px,
                   Color color = colors::kBlack);
  /// Pixels per world unit.
  double pixels_per_unit() const { return scale_; }
  /// Draws `values` (rows × cols) over `box`, row 0 at the top, colours from the viridis map
  /// scaled between the matrix's min and max.
  void heatmap(const MatrixRF& values, Box box);
  /// The PNG picture in file `png` drawn into `box` (its aspect kept, centred in the box); an
  /// Error naming the file if it cannot be read.
  void image(const std::string& png, Box box);

  /// Writes the drawing atomically: PNG for ".png", SVG for ".svg"; an Error otherwise.
  void save(const std::string& path) const;
  /// The drawing as pixels: height × width × 3 bytes, row-major, red, green, blue (Gymnasium's
  /// rgb_array), on white where nothing was drawn.
  std::vector<uint8_t> rgb() const;

  /// World to pixel coordinates.
  Point to_pixels(Point p) const;

 private:
  int width_, height_;
  Box world_;
  double scale_, offset_x_, offset_y_;
  cairo_surface_t* recording_ = nullptr;
  cairo_t* cr_ = nullptr;
};

/// The width (x) and height (y) in pixels of the PNG picture in file `png`; an Error naming the
/// file if it cannot be read.
Point png_size(const std::string& png);

/// The viridis colour for t in [0, 1] (clamped).
Color viridis(double t);

}  // namespace itorl::core
