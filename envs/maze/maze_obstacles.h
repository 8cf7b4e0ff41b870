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
  /// The demo step it was placed on (its point P lies between positions demo_step and
  /// demo_step + 1); -1 for obstacles not placed along a demo.
  int demo_step = -1;
  /// True if `p` lies inside or on the rectangle.
  bool contains(const Eigen::Vector2d& p) const;
  /// Distance from `p` to the rectangle (0 inside).
  double distance(const Eigen::Vector2d& p) const;
};

/// The demo step an episode starting at `start` starts from: the demo position nearest to it
/// (the first of equals). A training start is a demo state plus 0.1 · N(0, 1) noise on demo
/// positions a unit move apart; evaluation starts at the demo's first state, step 0.
Eigen::Index nearest_demo_step(const core::MatrixRF& path, const Eigen::Vector2d& start);

/// Draws the obstacles of one episode starting at `start` (reference `add_extra_static_obstacles`,
/// FACTS.md). `path` (T+1, 2) are the demo's positions and `actions` (T, 2) its actions. With s
/// the episode's start step (nearest_demo_step), a candidate step k > s needs actions k-1, k and
/// k+1 equal (a straight stretch) and position k at least start_clearance from `start` in the
/// larger axis distance; so nothing lies on the demo before the episode's start. An obstacle that
/// would cover `start` (within 0.1) or come within `goal_radius` of `goal` is dropped. All
/// randomness comes from `rng`, drawn in the same order whatever the options.
std::vector<Obstacle> place_obstacles(const core::MatrixRF& path, const core::MatrixRF& actions,
                                      const Eigen::Vector2d& start, const Eigen::Vector2d& goal,
                                      double goal_radius, const ObstacleOptions& options,
                                      core::Rng& rng);

}  // namespace itorl::envs
