#pragma once
// core::Curve and mean_curve: the mean of several runs' learning curves when the runs were
// measured at different x (evaluations fall at different env steps or minutes in each seed).

#include <vector>

namespace itorl::core {

/// One run's learning curve: y measured at x.
struct Curve {
  std::vector<double> x, y;
};

/// The mean over `runs` on a common x axis. Points whose x or y is not finite are dropped and
/// each curve is sorted by x; runs left with no point are ignored. Every remaining curve is
/// interpolated linearly at each x any of them was measured at, within the range they all cover
/// (the latest first x to the earliest last x), so each point of the result averages every run
/// and no run is extrapolated. Empty when those ranges do not overlap; a single run is returned
/// as it is (cleaned and sorted). An Error if a curve's x and y differ in length.
Curve mean_curve(const std::vector<Curve>& runs);

}  // namespace itorl::core
