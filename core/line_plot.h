#pragma once
// core::LinePlot: learning curves drawn on a Canvas (axes, ticks, legend), saved as PNG or SVG.

#include <string>
#include <vector>

#include "core/canvas.h"

namespace itorl::core {

/// A plot of named series y(x). NaN points are skipped (a series with gaps stays one line
/// between its finite points). Not thread-safe.
class LinePlot {
 public:
  LinePlot(std::string title, std::string x_label, std::string y_label);
  /// Adds a series; x and y must have the same length. `error`, empty or one per point (each
  /// >= 0, or NaN for none), draws a bar from y - error to y + error at each point (a standard
  /// error beside each rate).
  void add(const std::string& label, const std::vector<double>& x, const std::vector<double>& y,
           Color color, std::vector<double> error = {});
  /// The series' labels, in the order added (the legend's).
  std::vector<std::string> labels() const;
  /// The y values of the series labelled `label` (empty if none is).
  std::vector<double> values(const std::string& label) const;
  /// The x values of the series labelled `label` (empty if none is).
  std::vector<double> xs(const std::string& label) const;
  /// Fixes the y range (default: the data's); an Error unless finite with lo < hi.
  void set_y_range(double lo, double hi);
  /// A logarithmic x-axis (ticks at 1, 2, 5 × 10^k, or at the data's x values when fewer than
  /// two of those fall in range): points with x <= 0 are skipped.
  void set_log_x(bool on) { log_x_ = on; }
  /// Draws and writes the plot (width × height pixels); an Error if there is nothing to draw.
  /// Every other series is dashed (its markers larger), so curves on top of each other show.
  void save(const std::string& path, int width = 720, int height = 440) const;
  /// Draws the plot into `area` (pixels, y up) of `canvas`, whose world is its pixel grid; an
  /// Error naming `path` if there is nothing to draw.
  void draw(Canvas& canvas, Box area, const std::string& path) const;

 private:
  struct Series {
    std::string label;
    std::vector<double> x, y, error;
    Color color;
  };
  std::string title_, x_label_, y_label_;
  std::vector<Series> series_;
  bool fixed_y_ = false, log_x_ = false;
  double y_lo_ = 0, y_hi_ = 1;
};

/// Writes `panels` stacked top to bottom, each width × panel_height pixels, as one picture: plots
/// whose values differ in scale (a critic loss of 1000, an actor loss of 10) on axes of their own.
void save_panels(const std::vector<const LinePlot*>& panels, const std::string& path,
                 int width = 720, int panel_height = 300);

/// Round tick values for an axis over [lo, hi]: the multiples of the smallest step of the form
/// 1, 2 or 5 × 10^k that puts at most `max_ticks` of them inside the range (0.806..15 gives
/// 2, 4, ..., 14; 0..1 gives 0, 0.2, ..., 1); at least one, at least two when max_ticks >= 5.
/// A value within rounding of 0 is exactly 0. An Error unless lo < hi, both finite, the range
/// at least 1e-9 of its magnitude wide (narrower ticks could not be told apart), and
/// max_ticks in [3, 1000].
std::vector<double> nice_ticks(double lo, double hi, int max_ticks = 7);

/// Ticks of a logarithmic axis over [lo, hi]: the values 1, 2, 5 × 10^k inside it; only the
/// powers of ten if that gives more than 7; the distinct values of `data` (at most 7) if fewer
/// than two fall inside (12..40 gives 20; with data {12, 24} it gives 12, 24). An Error unless
/// 0 < lo <= hi, finite.
std::vector<double> log_ticks(double lo, double hi, const std::vector<double>& data = {});

/// A colour per series index, distinct for the first 8.
Color series_color(size_t i);

}  // namespace itorl::core
