#include "envs/maze/maze_options.h"

#include <cmath>
#include <string>

#include "core/error.h"

namespace itorl::envs {
namespace {
void require(bool ok, const char* key, const std::string& what, double value) {
  if (!ok)
    throw core::Error("", std::string("maze.") + key,
                      "must be " + what + ", got " + core::format_number(value));
}
bool finite(double v) { return std::isfinite(v); }
bool in(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }
}  // namespace

void validate(const MazeOptions& o) {
  require(o.cells >= 4 && o.cells <= 1000 && o.cells % 2 == 0, "cells", "even and in [4, 1000]",
          o.cells);
  require(in(o.cell_size, 0.01, 100), "cell_size", "in [0.01, 100]", o.cell_size);
  require(in(o.view_length, 0.01, 1000), "view_length", "in [0.01, 1000]", o.view_length);
  require(in(o.goal_radius, 0.001, 100), "goal_radius", "in [0.001, 100]", o.goal_radius);
  require(in(o.reward, 0, 1e6), "reward", "in [0, 1e6]", o.reward);
  require(in(o.time_limit_factor, 0, 100), "time_limit_factor", "in [0, 100]", o.time_limit_factor);
  // Factor 0: a fixed limit of time_limit_margin steps for every episode (the paper's 50).
  require(
      o.time_limit_margin >= (o.time_limit_factor == 0 ? 1 : 0) && o.time_limit_margin <= 100000,
      "time_limit_margin",
      o.time_limit_factor == 0 ? "in [1, 100000] with time_limit_factor 0 (a fixed limit)"
                               : "in [0, 100000]",
      o.time_limit_margin);
  require(o.record_time_limit >= 1 && o.record_time_limit <= 1000000, "record_time_limit",
          "in [1, 1e6]", o.record_time_limit);
  const ObstacleOptions& b = o.obstacle;
  require(finite(b.probability) && b.probability >= 0 && b.probability <= 1, "obstacle.probability",
          "in [0, 1]", b.probability);
  require(finite(b.block_probability) && b.block_probability >= 0 && b.block_probability <= 1,
          "obstacle.block_probability", "in [0, 1]", b.block_probability);
  require(b.max_count >= 0 && b.max_count <= 1000, "obstacle.max_count", "in [0, 1000]",
          b.max_count);
  require(b.skip_after >= 0 && b.skip_after <= 100000, "obstacle.skip_after", "in [0, 100000]",
          b.skip_after);
  require(in(b.start_clearance, 0, 1000), "obstacle.start_clearance", "in [0, 1000]",
          b.start_clearance);
  require(in(b.length_min, 0.01, 100), "obstacle.length_min", "in [0.01, 100]", b.length_min);
  require(in(b.length_max, b.length_min, 100), "obstacle.length_max",
          "in [obstacle.length_min, 100]", b.length_max);
  if (b.extent != "forward" && b.extent != "centred")
    throw core::Error("", "maze.obstacle.extent",
                      "expected \"forward\" or \"centred\", got \"" + b.extent + "\"");
  require(in(b.near_side, 0, 100), "obstacle.near_side", "in [0, 100]", b.near_side);
  // Both rectangles (across the path, width near + far; beside it, width far - near) need a width.
  require(in(b.far_side, b.near_side + 0.01, 100), "obstacle.far_side",
          "in [obstacle.near_side + 0.01, 100]", b.far_side);
  require(finite(o.goal_offset) && o.goal_offset >= 0 && o.goal_offset < o.cell_size / 2,
          "goal_offset", "in [0, cell_size / 2)", o.goal_offset);
  require(o.max_goal_distance >= 0 && o.max_goal_distance <= 1000000, "max_goal_distance",
          "in [0, 1e6]", o.max_goal_distance);
}

}  // namespace itorl::envs
