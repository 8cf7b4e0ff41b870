#pragma once
// Obstacles of the demo-navigation maze: rectangles placed across straight stretches of the
// task's demonstration (paper App. D.1; placement rules of the public reference, FACTS.md).

#include <array>
#include <vector>

#include <Eigen/Core>

#include "core/demo.h"
#include "core/rng.h"
#include "envs/maze/maze_options.h"

namespace itorl::envs {

/// A rectangle given by its four corners, counter-clockwise.
struct Obstacle {
  std::array<Eigen::Vector2d, 4> corners;
  /// True if `p` lies inside or on the rectangle.
  bool contains(const Eigen::Vector2d& p) const;
  /// Distance from `p` to the rectangle (0 inside).
  double distance(const Eigen::Vector2d& p) const;
};

/// Draws the obstacles of one episode. `path` (T+1, 2) are the demo's positions and `actions`
/// (T, 2) its actions; a candidate step k needs actions k-1, k and k+1 equal (a straight
/// stretch) and position k at least start_clearance from the demo's start. An obstacle that
/// would cover `start` (the episode's start, within 0.1) or come within `goal_radius` of `goal`
/// is dropped. All randomness comes from `rng`.
std::vector<Obstacle> place_obstacles(const core::MatrixRF& path, const core::MatrixRF& actions,
                                      const Eigen::Vector2d& start, const Eigen::Vector2d& goal,
                                      double goal_radius, const ObstacleOptions& options,
                                      core::Rng& rng);

}  // namespace itorl::envs
