#include "core/curve.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/error.h"

namespace itorl::core {
namespace {

// y of a sorted, cleaned curve at x inside its range (linear between neighbours).
double interpolate(const Curve& c, double x) {
  const auto hi = std::lower_bound(c.x.begin(), c.x.end(), x);
  const size_t j = static_cast<size_t>(hi - c.x.begin());
  if (j < c.x.size() && c.x[j] == x) return c.y[j];
  const size_t i = j - 1;  // c.x[i] < x < c.x[j]: x lies inside the range
  const double t = (x - c.x[i]) / (c.x[j] - c.x[i]);
  return c.y[i] + t * (c.y[j] - c.y[i]);
}

}  // namespace

Curve mean_curve(const std::vector<Curve>& runs) {
  std::vector<Curve> clean;
  for (const auto& r : runs) {
    if (r.x.size() != r.y.size()) throw Error("", "curve", "x and y differ in length");
    std::vector<std::pair<double, double>> points;
    for (size_t i = 0; i < r.x.size(); ++i)
      if (std::isfinite(r.x[i]) && std::isfinite(r.y[i])) points.emplace_back(r.x[i], r.y[i]);
    if (points.empty()) continue;
    std::stable_sort(points.begin(), points.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    Curve c;
    for (const auto& [x, y] : points) {
      if (!c.x.empty() && c.x.back() == x) {
        c.y.back() = y;  // the same x twice: the later row wins
        continue;
      }
      c.x.push_back(x);
      c.y.push_back(y);
    }
    clean.push_back(std::move(c));
  }
  if (clean.empty()) return {};
  if (clean.size() == 1) return clean.front();

  double lo = clean.front().x.front(), hi = clean.front().x.back();
  for (const auto& c : clean) lo = std::max(lo, c.x.front()), hi = std::min(hi, c.x.back());
  if (lo > hi) return {};
  std::vector<double> xs;
  for (const auto& c : clean)
    for (double x : c.x)
      if (x >= lo && x <= hi) xs.push_back(x);
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());

  Curve mean;
  for (double x : xs) {
    double sum = 0;
    for (const auto& c : clean) sum += interpolate(c, x);
    mean.x.push_back(x);
    mean.y.push_back(sum / static_cast<double>(clean.size()));
  }
  return mean;
}

}  // namespace itorl::core
