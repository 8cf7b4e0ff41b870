#include "core/line_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace itorl::core {

LinePlot::LinePlot(std::string title, std::string x_label, std::string y_label)
    : title_(std::move(title)), x_label_(std::move(x_label)), y_label_(std::move(y_label)) {}

void LinePlot::add(const std::string& label, const std::vector<double>& x,
                   const std::vector<double>& y, Color color, std::vector<double> error) {
  if (x.size() != y.size()) throw Error("", label, "x and y differ in length");
  if (!error.empty() && error.size() != y.size())
    throw Error("", label,
                "expected one error per point (" + std::to_string(y.size()) + "), got " +
                    std::to_string(error.size()));
  for (const double e : error)
    if (e < 0 || std::isinf(e))
      throw Error("", label, "an error bar must be finite and >= 0, or NaN for none");
  series_.push_back({label, x, y, std::move(error), color});
}

void LinePlot::set_y_range(double lo, double hi) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi))
    throw Error("", "y range", "must be finite with lo < hi");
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

std::vector<double> nice_ticks(double lo, double hi, int max_ticks) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi) || !std::isfinite(hi - lo))
    throw Error("", "ticks", "the axis range must be finite with lo < hi");
  if (max_ticks < 3 || max_ticks > 1000) throw Error("", "ticks", "max_ticks must be in [3, 1000]");
  // Ticks a few ulps apart cannot be told apart (nor labelled); LinePlot widens a flat range
  // before it gets here.
  if (hi - lo < 1e-9 * std::max(std::abs(lo), std::abs(hi)) || (hi - lo) / max_ticks < 1e-290)
    throw Error("", "ticks", "the axis range is too narrow for distinct ticks");
  // From a step certainly too fine (10^floor(log10(span / max)) / 10 gives at least 10 × max
  // ticks) upwards through 1, 2, 5 × 10^k, each at most 2.5 × the last. The first that fits:
  // the one before put more than max ticks in the range, so the range spans at least
  // max × step / 2.5 and holds at least floor(max / 2.5) multiples of this step. The checks
  // above keep |lo / step| below 1e15, so the multiples are counted exactly.
  for (int e = static_cast<int>(std::floor(std::log10((hi - lo) / max_ticks))) - 1;; ++e)
    for (const double m : {1.0, 2.0, 5.0}) {
      const double step = m * std::pow(10.0, e);
      const double first = std::ceil(lo / step - 1e-9), last = std::floor(hi / step + 1e-9);
      if (last - first + 1 > max_ticks) continue;
      std::vector<double> ticks;
      for (int i = 0; i < static_cast<int>(last - first) + 1; ++i) {
        const double k = first + i;
        ticks.push_back(k == 0 ? 0.0 : k * step);
      }
      return ticks;
    }
}

std::vector<double> log_ticks(double lo, double hi, const std::vector<double>& data) {
  if (!(lo > 0) || !(hi >= lo) || !std::isfinite(hi))
    throw Error("", "ticks", "a logarithmic axis needs 0 < lo <= hi, both finite");
  std::vector<double> all, decades;
  for (int e = static_cast<int>(std::floor(std::log10(lo))) - 1;
       e <= static_cast<int>(std::ceil(std::log10(hi))) + 1; ++e)
    for (const double m : {1.0, 2.0, 5.0}) {
      const double v = m * std::pow(10.0, e);
      if (v < lo * (1 - 1e-9) || v > hi * (1 + 1e-9)) continue;
      all.push_back(v);
      if (m == 1.0) decades.push_back(v);
    }
  if (all.size() > 7) all = decades;
  if (all.size() >= 2) return all;
  std::vector<double> own = data;
  std::sort(own.begin(), own.end());
  own.erase(std::unique(own.begin(), own.end()), own.end());
  if (own.size() > 7) own.resize(7);
  return own;
}

namespace {

std::string tick(double v, int precision) {
  char b[48];
  const double a = std::abs(v);
  if (a >= 1e6)
    std::snprintf(b, sizeof b, "%.*gM", precision, v / 1e6);
  else if (a >= 1e3)
    std::snprintf(b, sizeof b, "%.*gk", precision, v / 1e3);
  else
    std::snprintf(b, sizeof b, "%.*g", precision, v);
  return b;
}

// Labels for round ticks: 3 significant digits, more if two neighbours would read the same
// (1.5M and 1.52M, not 1.5M twice).
std::vector<std::string> tick_labels(const std::vector<double>& ticks) {
  for (int precision = 3;; ++precision) {
    std::vector<std::string> labels;
    for (const double v : ticks) labels.push_back(tick(v, precision));
    bool distinct = true;
    for (size_t i = 1; i < labels.size(); ++i) distinct &= labels[i] != labels[i - 1];
    if (distinct || precision >= 15) return labels;
  }
}

// A range of (nearly) one value, as a single point or a flat curve gives: centred on it, wide
// enough to draw and label.
void widen_flat(double& lo, double& hi) {
  if (hi - lo >= 1e-6 * std::max({1.0, std::abs(lo), std::abs(hi)})) return;
  const double mid = lo / 2 + hi / 2, half = 0.5 * std::max(1.0, std::abs(mid) * 1e-3);
  lo = mid - half;
  hi = mid + half;
}

}  // namespace

void LinePlot::save(const std::string& path, int width, int height) const {
  Canvas c(width, height, {0, 0, static_cast<double>(width), static_cast<double>(height)});
  c.clear();
  draw(c, {0, 0, static_cast<double>(width), static_cast<double>(height)}, path);
  c.save(path);
}

void save_panels(const std::vector<const LinePlot*>& panels, const std::string& path, int width,
                 int panel_height) {
  if (panels.empty()) throw Error(path, "", "no panels to draw");
  const double w = width, h = panel_height, total = h * static_cast<double>(panels.size());
  Canvas c(width, static_cast<int>(total), {0, 0, w, total});
  c.clear();
  // Top to bottom, in the order given (the canvas's y points up).
  for (size_t k = 0; k < panels.size(); ++k)
    panels[k]->draw(
        c, {0, total - h * static_cast<double>(k + 1), w, total - h * static_cast<double>(k)},
        path);
  c.save(path);
}

void LinePlot::draw(Canvas& c, Box area, const std::string& path) const {
  // On a log axis every x is drawn at log10(x), and points at x <= 0 are left out.
  auto usable = [&](double x, double y) {
    return std::isfinite(x) && std::isfinite(y) && (!log_x_ || x > 0);
  };
  auto ux = [&](double x) { return log_x_ ? std::log10(x) : x; };
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  std::vector<double> xs;
  for (const auto& s : series_)
    for (size_t i = 0; i < s.x.size(); ++i)
      if (usable(s.x[i], s.y[i])) {
        xs.push_back(s.x[i]);
        x0 = std::min(x0, s.x[i]);
        x1 = std::max(x1, s.x[i]);
        y0 = std::min(y0, s.y[i]);
        y1 = std::max(y1, s.y[i]);
      }
  if (!std::isfinite(x0))
    throw Error(path, "", "nothing to plot in '" + title_ + "': no finite points");
  if (fixed_y_) {
    y0 = y_lo_;
    y1 = y_hi_;
  }
  std::vector<double> x_ticks;
  if (log_x_) {
    if (x1 / x0 < 1.0 + 1e-6) x0 /= 2, x1 *= 2;  // one x value: a decade around it
    x_ticks = log_ticks(x0, x1, xs);
  } else {
    widen_flat(x0, x1);
    x_ticks = nice_ticks(x0, x1);
  }
  widen_flat(y0, y1);
  const double u0 = ux(x0), u1 = ux(x1);
  // Pixel layout: the canvas world is the pixel grid itself (y up), margins for labels.
  // The legend's column: 150 px, or wide enough for the longest label at 12 px (its line and
  // gaps take 46), up to 40 % of the picture; a label longer still is drawn smaller (below).
  double label_px = 0;
  for (const auto& s : series_) label_px = std::max(label_px, c.text_width(s.label, 12));
  const double legend = std::max(150.0, std::min(label_px + 50, 0.4 * (area.x1 - area.x0)));
  // Above the frame: the title's line, then the y axis's label on a line of its own (on one
  // line, a long label ran into the title).
  const double left = area.x0 + 70, right = area.x1 - legend, bottom = area.y0 + 50,
               top = area.y1 - 52.0;
  auto px = [&](double x, double y) {
    return Point{left + (ux(x) - u0) / (u1 - u0) * (right - left),
                 bottom + (y - y0) / (y1 - y0) * (top - bottom)};
  };
  c.rect({left, bottom, right, top}, {0, 0, 0, 0}, colors::kBlack);
  // Grid lines and labels at round values inside the data range (not the range split evenly:
  // 0.806, 3.63, 6.46, ... is hard to read off).
  const Color grid{0.9, 0.9, 0.9, 1};
  const auto y_ticks = nice_ticks(y0, y1);
  const auto x_labels = tick_labels(x_ticks), y_labels = tick_labels(y_ticks);
  for (size_t i = 0; i < x_ticks.size(); ++i) {
    const Point p = px(x_ticks[i], y0);
    c.line({p.x, bottom}, {p.x, top}, grid);
    c.text({p.x - 12, bottom - 18}, x_labels[i], 11);
  }
  for (size_t i = 0; i < y_ticks.size(); ++i) {
    const Point p = px(x0, y_ticks[i]);
    c.line({left, p.y}, {right, p.y}, grid);
    c.text({left - 45, p.y - 4}, y_labels[i], 11);
  }
  c.rect({left, bottom, right, top}, {0, 0, 0, 0}, colors::kBlack);
  // Fitted to the picture: a title as long as a run path is drawn smaller, not cut at the edge.
  c.text_fitted({area.x0 + 6, top + 32}, title_, 14, area.x1 - area.x0 - 16);
  c.text({(left + right) / 2 - 30, area.y0 + 12}, x_label_, 12);
  c.text_fitted({area.x0 + 6, top + 8}, y_label_, 12, right - area.x0 - 10);
  for (size_t k = 0; k < series_.size(); ++k) {
    const auto& s = series_[k];
    std::vector<Point> points;
    for (size_t i = 0; i < s.x.size(); ++i)
      if (usable(s.x[i], s.y[i])) points.push_back(px(s.x[i], std::clamp(s.y[i], y0, y1)));
    // Every other series dashed, so that curves lying on each other both stay visible.
    const bool dashed = k % 2 == 1;
    c.polyline(points, s.color, 2.0, dashed);
    for (size_t i = 0; i < s.error.size(); ++i) {
      if (!usable(s.x[i], s.y[i]) || !(s.error[i] > 0)) continue;
      const Point lo = px(s.x[i], std::clamp(s.y[i] - s.error[i], y0, y1)),
                  hi = px(s.x[i], std::clamp(s.y[i] + s.error[i], y0, y1));
      c.line(lo, hi, s.color, 1.5);
      c.line({lo.x - 4, lo.y}, {lo.x + 4, lo.y}, s.color, 1.5);
      c.line({hi.x - 4, hi.y}, {hi.x + 4, hi.y}, s.color, 1.5);
    }
    for (const auto& p : points) c.circle(p, dashed ? 3.5 : 2.5, s.color);
    const double ly = top - 18.0 * static_cast<double>(k) - 10;
    c.line({right + 12, ly}, {right + 36, ly}, s.color, 3.0, dashed);
    c.text_fitted({right + 42, ly - 4}, s.label, 12, area.x1 - right - 46);
  }
}

std::vector<std::string> LinePlot::labels() const {
  std::vector<std::string> out;
  for (const auto& s : series_) out.push_back(s.label);
  return out;
}

std::vector<double> LinePlot::xs(const std::string& label) const {
  for (const auto& s : series_)
    if (s.label == label) return s.x;
  return {};
}

std::vector<double> LinePlot::values(const std::string& label) const {
  for (const auto& s : series_)
    if (s.label == label) return s.y;
  return {};
}

}  // namespace itorl::core
