#include "envs/maze_options.h"

namespace itorl::envs {
namespace {
template <class T>
void read(const nlohmann::json& j, const char* key, T& out) {
  if (j.contains(key)) out = j.at(key).get<T>();
}
}  // namespace

void to_json(nlohmann::json& j, const ObstacleOptions& o) {
  j = {{"probability", o.probability},
       {"max_count", o.max_count},
       {"length_min", o.length_min},
       {"length_max", o.length_max},
       {"near_side", o.near_side},
       {"far_side", o.far_side},
       {"block_probability", o.block_probability},
       {"start_clearance", o.start_clearance},
       {"skip_after", o.skip_after}};
}

void from_json(const nlohmann::json& j, ObstacleOptions& o) {
  read(j, "probability", o.probability);
  read(j, "max_count", o.max_count);
  read(j, "length_min", o.length_min);
  read(j, "length_max", o.length_max);
  read(j, "near_side", o.near_side);
  read(j, "far_side", o.far_side);
  read(j, "block_probability", o.block_probability);
  read(j, "start_clearance", o.start_clearance);
  read(j, "skip_after", o.skip_after);
}

void to_json(nlohmann::json& j, const MazeOptions& o) {
  j = {{"cells", o.cells},
       {"cell_size", o.cell_size},
       {"coordinates", o.coordinates},
       {"obstacles", o.obstacles},
       {"view_length", o.view_length},
       {"goal_radius", o.goal_radius},
       {"reward", o.reward},
       {"time_limit_factor", o.time_limit_factor},
       {"time_limit_margin", o.time_limit_margin},
       {"record_time_limit", o.record_time_limit},
       {"obstacle", o.obstacle}};
}

void from_json(const nlohmann::json& j, MazeOptions& o) {
  read(j, "cells", o.cells);
  read(j, "cell_size", o.cell_size);
  read(j, "coordinates", o.coordinates);
  read(j, "obstacles", o.obstacles);
  read(j, "view_length", o.view_length);
  read(j, "goal_radius", o.goal_radius);
  read(j, "reward", o.reward);
  read(j, "time_limit_factor", o.time_limit_factor);
  read(j, "time_limit_margin", o.time_limit_margin);
  read(j, "record_time_limit", o.record_time_limit);
  read(j, "obstacle", o.obstacle);
}

}  // namespace itorl::envs
