#include "envs/maze/maze_options.h"

#include <cmath>
#include <string>

#include "core/error.h"

namespace itorl::envs {
namespace {
void require(bool ok, const char* key, const std::string& what, double value) {
  if (!ok)
    throw core::Error("", std::string("maze.") + key,
                      "must be " + what + ", got " + std::to_string(value));
}
bool finite(double v) { return std::isfinite(v); }
}  // namespace

void validate(const MazeOptions& o) {
  require(o.cells >= 4 && o.cells % 2 == 0, "cells", "even and at least 4", o.cells);
  require(finite(o.cell_size) && o.cell_size > 0, "cell_size", "positive", o.cell_size);
  require(finite(o.view_length) && o.view_length > 0, "view_length", "positive", o.view_length);
  require(finite(o.goal_radius) && o.goal_radius > 0, "goal_radius", "positive", o.goal_radius);
  require(finite(o.reward) && o.reward >= 0, "reward", ">= 0", o.reward);
  require(finite(o.time_limit_factor) && o.time_limit_factor > 0 && o.time_limit_factor < 1e6,
          "time_limit_factor", "positive", o.time_limit_factor);
  require(o.time_limit_margin >= 0, "time_limit_margin", ">= 0", o.time_limit_margin);
  require(o.record_time_limit >= 1, "record_time_limit", ">= 1", o.record_time_limit);
  const ObstacleOptions& b = o.obstacle;
  require(finite(b.probability) && b.probability >= 0 && b.probability <= 1, "obstacle.probability",
          "in [0, 1]", b.probability);
  require(finite(b.block_probability) && b.block_probability >= 0 && b.block_probability <= 1,
          "obstacle.block_probability", "in [0, 1]", b.block_probability);
  require(b.max_count >= 0, "obstacle.max_count", ">= 0", b.max_count);
  require(b.skip_after >= 0, "obstacle.skip_after", ">= 0", b.skip_after);
  require(finite(b.start_clearance) && b.start_clearance >= 0, "obstacle.start_clearance", ">= 0",
          b.start_clearance);
  require(finite(b.length_min) && b.length_min >= 0.01, "obstacle.length_min", ">= 0.01",
          b.length_min);
  require(finite(b.length_max) && b.length_max >= b.length_min, "obstacle.length_max",
          ">= obstacle.length_min", b.length_max);
  require(finite(b.near_side) && b.near_side >= 0, "obstacle.near_side", ">= 0", b.near_side);
  // Both rectangles (across the path, width near + far; beside it, width far - near) need a width.
  require(finite(b.far_side) && b.far_side >= b.near_side + 0.01, "obstacle.far_side",
          ">= obstacle.near_side + 0.01", b.far_side);
  require(finite(o.goal_offset) && o.goal_offset >= 0 && o.goal_offset < o.cell_size / 2,
          "goal_offset", "in [0, cell_size / 2)", o.goal_offset);
  require(o.max_goal_distance >= 0, "max_goal_distance", ">= 0", o.max_goal_distance);
}

}  // namespace itorl::envs
