#include "core/line_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace itorl::core {

LinePlot::LinePlot(std::string title, std::string x_label, std::string y_label)
    : title_(std::move(title)), x_label_(std::move(x_label)), y_label_(std::move(y_label)) {}

void LinePlot::add(const std::string& label, const std::vector<double>& x,
                   const std::vector<double>& y, Color color) {
  if (x.size() != y.size()) throw Error("", label, "x and y differ in length");
  series_.push_back({label, x, y, color});
}

void LinePlot::set_y_range(double lo, double hi) {
  fixed_y_ = true;
  y_lo_ = lo;
  y_hi_ = hi;
}

Color series_color(size_t i) {
  static const Color palette[8] = {
      {0.12, 0.47, 0.71, 1}, {1.0, 0.5, 0.05, 1},   {0.17, 0.63, 0.17, 1}, {0.84, 0.15, 0.16, 1},
      {0.58, 0.40, 0.74, 1}, {0.55, 0.34, 0.29, 1}, {0.89, 0.47, 0.76, 1}, {0.5, 0.5, 0.5, 1}};
  return palette[i % 8];
}

namespace {
std::string tick(double v) {
  char b[32];
  const double a = std::abs(v);
  if (a >= 1e6)
    std::snprintf(b, sizeof b, "%.3gM", v / 1e6);
  else if (a >= 1e3)
    std::snprintf(b, sizeof b, "%.3gk", v / 1e3);
  else
    std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}
}  // namespace

void LinePlot::save(const std::string& path, int width, int height) const {
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  for (const auto& s : series_)
    for (size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
        x0 = std::min(x0, s.x[i]);
        x1 = std::max(x1, s.x[i]);
        y0 = std::min(y0, s.y[i]);
        y1 = std::max(y1, s.y[i]);
      }
  if (!std::isfinite(x0)) throw Error(path, "", "nothing to plot: no finite points");
  if (fixed_y_) {
    y0 = y_lo_;
    y1 = y_hi_;
  }
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y1 = y0 + 1;
  // Pixel layout: the canvas world is the pixel grid itself (y up), margins for labels.
  Canvas c(width, height, {0, 0, static_cast<double>(width), static_cast<double>(height)});
  c.clear();
  const double left = 70, right = width - 150.0, bottom = 50, top = height - 40.0;
  auto px = [&](double x, double y) {
    return Point{left + (x - x0) / (x1 - x0) * (right - left),
                 bottom + (y - y0) / (y1 - y0) * (top - bottom)};
  };
  c.rect({left, bottom, right, top}, {0, 0, 0, 0}, colors::kBlack);
  for (int i = 0; i <= 5; ++i) {
    const double fx = x0 + (x1 - x0) * i / 5, fy = y0 + (y1 - y0) * i / 5;
    const Point bx = px(fx, y0), ly = px(x0, fy);
    c.line({bx.x, bottom}, {bx.x, top}, {0.9, 0.9, 0.9, 1});
    c.line({left, ly.y}, {right, ly.y}, {0.9, 0.9, 0.9, 1});
    c.text({bx.x - 12, bottom - 18}, tick(fx), 11);
    c.text({left - 45, ly.y - 4}, tick(fy), 11);
  }
  c.rect({left, bottom, right, top}, {0, 0, 0, 0}, colors::kBlack);
  c.text({left, top + 15}, title_, 14);
  c.text({(left + right) / 2 - 30, 12}, x_label_, 12);
  c.text({6, top + 15}, y_label_, 12);
  for (size_t k = 0; k < series_.size(); ++k) {
    const auto& s = series_[k];
    std::vector<Point> points;
    for (size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
        points.push_back(px(s.x[i], std::clamp(s.y[i], y0, y1)));
    c.polyline(points, s.color, 2.0);
    for (const auto& p : points) c.circle(p, 2.5, s.color);
    const double ly = top - 18.0 * static_cast<double>(k) - 10;
    c.line({right + 12, ly}, {right + 36, ly}, s.color, 3.0);
    c.text({right + 42, ly - 4}, s.label, 12);
  }
  c.save(path);
}

}  // namespace itorl::core
