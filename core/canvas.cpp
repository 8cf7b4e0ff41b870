#include "core/canvas.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>

#include "core/atomic_file.h"
#include "core/error.h"

namespace itorl::core {

Canvas::Canvas(int width, int height, Box world) : width_(width), height_(height), world_(world) {
  if (width <= 0 || height <= 0) throw Error("canvas size must be positive");
  const double w = world.x1 - world.x0, h = world.y1 - world.y0;
  if (!(w > 0 && h > 0)) throw Error("canvas world box must have a positive size");
  scale_ = std::min(width / w, height / h);
  offset_x_ = (width - scale_ * w) / 2;
  offset_y_ = (height - scale_ * h) / 2;
  cairo_rectangle_t extents{0, 0, static_cast<double>(width), static_cast<double>(height)};
  recording_ = cairo_recording_surface_create(CAIRO_CONTENT_COLOR_ALPHA, &extents);
  cr_ = cairo_create(recording_);
  cairo_set_line_cap(cr_, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_join(cr_, CAIRO_LINE_JOIN_ROUND);
}

Canvas::~Canvas() {
  cairo_destroy(cr_);
  cairo_surface_destroy(recording_);
}

Point Canvas::to_pixels(Point p) const {
  return {offset_x_ + (p.x - world_.x0) * scale_, offset_y_ + (world_.y1 - p.y) * scale_};
}

namespace {
void source(cairo_t* cr, Color c) { cairo_set_source_rgba(cr, c.r, c.g, c.b, c.a); }
}  // namespace

void Canvas::clear(Color color) {
  source(cr_, color);
  cairo_paint(cr_);
}

void Canvas::polyline(const std::vector<Point>& points, Color color, double width_px, bool dashed) {
  if (points.size() < 2) return;
  for (size_t i = 0; i < points.size(); ++i) {
    const Point p = to_pixels(points[i]);
    if (i == 0)
      cairo_move_to(cr_, p.x, p.y);
    else
      cairo_line_to(cr_, p.x, p.y);
  }
  source(cr_, color);
  cairo_set_line_width(cr_, width_px);
  const double dash[2] = {4.0, 4.0};
  cairo_set_dash(cr_, dash, dashed ? 2 : 0, 0);
  cairo_stroke(cr_);
  cairo_set_dash(cr_, nullptr, 0, 0);
}

void Canvas::line(Point a, Point b, Color color, double width_px, bool dashed) {
  polyline({a, b}, color, width_px, dashed);
}

void Canvas::circle(Point centre, double radius_px, Color fill) {
  const Point p = to_pixels(centre);
  cairo_new_sub_path(cr_);
  cairo_arc(cr_, p.x, p.y, radius_px, 0, 2 * M_PI);
  source(cr_, fill);
  cairo_fill(cr_);
}

void Canvas::polygon(const std::vector<Point>& corners, Color fill, Color outline) {
  if (corners.size() < 3) return;
  for (size_t i = 0; i < corners.size(); ++i) {
    const Point p = to_pixels(corners[i]);
    if (i == 0)
      cairo_move_to(cr_, p.x, p.y);
    else
      cairo_line_to(cr_, p.x, p.y);
  }
  cairo_close_path(cr_);
  source(cr_, fill);
  if (outline.a > 0) {
    cairo_fill_preserve(cr_);
    source(cr_, outline);
    cairo_set_line_width(cr_, 1.0);
    cairo_stroke(cr_);
  } else {
    cairo_fill(cr_);
  }
}

void Canvas::rect(Box b, Color fill, Color outline) {
  polygon({{b.x0, b.y0}, {b.x1, b.y0}, {b.x1, b.y1}, {b.x0, b.y1}}, fill, outline);
}

void Canvas::text(Point at, const std::string& text, double size_px, Color color) {
  const Point p = to_pixels(at);
  cairo_select_font_face(cr_, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr_, size_px);
  source(cr_, color);
  cairo_move_to(cr_, p.x, p.y);
  cairo_show_text(cr_, text.c_str());
  cairo_new_path(cr_);
}

double Canvas::text_width(const std::string& text, double size_px) const {
  cairo_select_font_face(cr_, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr_, size_px);
  cairo_text_extents_t extents;
  cairo_text_extents(cr_, text.c_str(), &extents);
  return extents.x_advance;
}

double Canvas::fitted_size(const std::string& text, double size_px, double max_width_px) const {
  const double width = text_width(text, size_px);
  if (!(width > max_width_px) || max_width_px <= 0) return size_px;
  // Glyph widths scale with the size up to hinting: a little under proportional, to be sure.
  double size = size_px * max_width_px / width * 0.98;
  while (size > 1 && text_width(text, size) > max_width_px) size *= 0.95;
  return size;
}

void Canvas::text_fitted(Point at, const std::string& text, double size_px, double max_width_px,
                         Color color) {
  this->text(at, text, fitted_size(text, size_px, max_width_px), color);
}

Color viridis(double t) {
  // Five anchor colours of matplotlib's viridis, interpolated linearly.
  static const Color anchors[5] = {{0.267, 0.005, 0.329, 1},
                                   {0.229, 0.322, 0.546, 1},
                                   {0.128, 0.567, 0.551, 1},
                                   {0.369, 0.789, 0.383, 1},
                                   {0.993, 0.906, 0.144, 1}};
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0) * 4;
  const int i = std::min(3, static_cast<int>(t));
  const double f = t - i;
  const Color &a = anchors[i], &b = anchors[i + 1];
  return {a.r + f * (b.r - a.r), a.g + f * (b.g - a.g), a.b + f * (b.b - a.b), 1};
}

void Canvas::heatmap(const MatrixRF& values, Box box) {
  if (values.size() == 0) return;
  const double lo = values.minCoeff(), hi = values.maxCoeff();
  const double span = hi > lo ? hi - lo : 1.0;
  const double cw = (box.x1 - box.x0) / values.cols(), ch = (box.y1 - box.y0) / values.rows();
  for (Eigen::Index r = 0; r < values.rows(); ++r)
    for (Eigen::Index c = 0; c < values.cols(); ++c) {
      const double x0 = box.x0 + c * cw, y1 = box.y1 - r * ch;
      rect({x0, y1 - ch, x0 + cw, y1}, viridis((values(r, c) - lo) / span));
    }
}

namespace {
// The picture in a PNG file, or an Error naming it; the caller destroys it.
cairo_surface_t* read_png(const std::string& png) {
  cairo_surface_t* picture = cairo_image_surface_create_from_png(png.c_str());
  if (cairo_surface_status(picture) != CAIRO_STATUS_SUCCESS) {
    const std::string why = cairo_status_to_string(cairo_surface_status(picture));
    cairo_surface_destroy(picture);
    throw Error(png, "", "cannot read the picture: " + why);
  }
  return picture;
}
}  // namespace

Point png_size(const std::string& png) {
  cairo_surface_t* picture = read_png(png);
  const Point size{static_cast<double>(cairo_image_surface_get_width(picture)),
                   static_cast<double>(cairo_image_surface_get_height(picture))};
  cairo_surface_destroy(picture);
  return size;
}

void Canvas::image(const std::string& png, Box box) {
  cairo_surface_t* picture = read_png(png);
  const Point a = to_pixels({box.x0, box.y1}),
              b = to_pixels({box.x1, box.y0});  // top left, bottom right
  const double w = cairo_image_surface_get_width(picture),
               h = cairo_image_surface_get_height(picture);
  const double fit = std::min((b.x - a.x) / w, (b.y - a.y) / h);
  cairo_save(cr_);
  cairo_translate(cr_, a.x + ((b.x - a.x) - fit * w) / 2, a.y + ((b.y - a.y) - fit * h) / 2);
  cairo_scale(cr_, fit, fit);
  cairo_set_source_surface(cr_, picture, 0, 0);  // the recording keeps its own reference
  cairo_paint(cr_);
  cairo_restore(cr_);
  cairo_surface_destroy(picture);
}

void Canvas::save(const std::string& path) const {
  const auto dot = path.rfind('.');
  std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return std::tolower(ch); });
  if (ext != "png" && ext != "svg")
    throw Error(path, "", "unknown picture format '." + ext + "' (expected .png or .svg)");
  if (cairo_status(cr_) != CAIRO_STATUS_SUCCESS)  // a drawing call failed: later ones were dropped
    throw Error(path, "",
                std::string("drawing failed: ") + cairo_status_to_string(cairo_status(cr_)));
  // Drawn into memory, then written as every file is (AtomicFile): a full disk is then an error
  // naming the cause, where cairo's own file writer says only "error while writing".
  std::string bytes;
  const auto append = [](void* to, const unsigned char* data, unsigned int size) {
    static_cast<std::string*>(to)->append(reinterpret_cast<const char*>(data), size);
    return CAIRO_STATUS_SUCCESS;
  };
  cairo_surface_t* target =
      ext == "png" ? cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width_, height_)
                   : cairo_svg_surface_create_for_stream(append, &bytes, width_, height_);
  cairo_t* cr = cairo_create(target);
  cairo_set_source_surface(cr, recording_, 0, 0);
  cairo_paint(cr);
  cairo_destroy(cr);
  cairo_status_t status = CAIRO_STATUS_SUCCESS;
  if (ext == "png") status = cairo_surface_write_to_png_stream(target, append, &bytes);
  cairo_surface_finish(target);
  if (status == CAIRO_STATUS_SUCCESS) status = cairo_surface_status(target);
  cairo_surface_destroy(target);
  if (status != CAIRO_STATUS_SUCCESS)
    throw Error(path, "", std::string("cannot draw picture: ") + cairo_status_to_string(status));
  AtomicFile out(path);
  out.write(bytes);
  out.commit();
}

std::vector<uint8_t> Canvas::rgb() const {
  if (cairo_status(cr_) != CAIRO_STATUS_SUCCESS)
    throw Error("", "render",
                std::string("drawing failed: ") + cairo_status_to_string(cairo_status(cr_)));
  cairo_surface_t* target = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width_, height_);
  cairo_t* cr = cairo_create(target);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_set_source_surface(cr, recording_, 0, 0);
  cairo_paint(cr);
  cairo_destroy(cr);
  cairo_surface_flush(target);
  const cairo_status_t status = cairo_surface_status(target);
  std::vector<uint8_t> out;
  if (status == CAIRO_STATUS_SUCCESS) {
    out.resize(static_cast<size_t>(width_) * static_cast<size_t>(height_) * 3);
    const unsigned char* data = cairo_image_surface_get_data(target);
    const int stride = cairo_image_surface_get_stride(target);
    for (int y = 0; y < height_; ++y) {
      // RGB24: one native-endian 32-bit word per pixel, 0x00RRGGBB.
      const auto* row =
          reinterpret_cast<const uint32_t*>(data + static_cast<ptrdiff_t>(y) * stride);
      uint8_t* to = out.data() + static_cast<size_t>(y) * static_cast<size_t>(width_) * 3;
      for (int x = 0; x < width_; ++x) {
        const uint32_t p = row[x];
        to[3 * x] = static_cast<uint8_t>(p >> 16);
        to[3 * x + 1] = static_cast<uint8_t>(p >> 8);
        to[3 * x + 2] = static_cast<uint8_t>(p);
      }
    }
  }
  cairo_surface_destroy(target);
  if (status != CAIRO_STATUS_SUCCESS)
    throw Error("", "render", std::string("cannot draw: ") + cairo_status_to_string(status));
  return out;
}

}  // namespace itorl::core
