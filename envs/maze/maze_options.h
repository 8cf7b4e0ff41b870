#pragma once
// envs::MazeOptions: every setting of the demo-navigation maze, with the paper's defaults
// (App. D.1) and the public reference's where the paper is silent (../shared/FACTS.md).

#include <string>

#include <nlohmann/json.hpp>

namespace itorl::envs {

/// Where obstacles go (reference `add_extra_static_obstacles`): along straight stretches of the
/// task's demonstration ahead of the episode's start, drawn anew for every episode, never in the
/// demo when it was recorded.
struct ObstacleOptions {
  double probability = 0.1;  ///< chance per candidate demo step (paper p = 0.1)
  int max_count = 4;         ///< at most this many per episode (paper)
  double length_min = 1.1;   ///< extent along the path, drawn in [length_min, length_max]
  double length_max = 1.3;
  /// How the rectangle lies along the path from its point P (drawn between two demo positions):
  /// "forward" from P by its length (the reference; it covers the one demo position after P),
  /// or "centred" on P (itorl before issue 16; it usually covers the positions on both sides).
  std::string extent = "forward";
  double near_side = 0.35;         ///< one long side this far to one side of the path
  double far_side = 1.001;         ///< the other this far across it (width 1.351, paper "1.35")
  double block_probability = 0.8;  ///< chance the far side crosses the path (blocks it)
  /// No obstacle on demo steps closer than this to the episode's start, in the larger of the two
  /// axis distances (the reference's max |Δx|, |Δy|); demo steps before the start get none.
  double start_clearance = 2.0;
  int skip_after = 4;  ///< demo steps skipped after one is placed
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ObstacleOptions, probability, max_count, length_min,
                                                length_max, extent, near_side, far_side,
                                                block_probability, start_clearance, skip_after)

/// The maze env's options. `coordinates` and `obstacles` come from the suite name.
struct MazeOptions {
  int cells = 12;            ///< cells per side (world side = cells · cell_size = 24)
  double cell_size = 2.0;    ///< path width (paper: 2)
  bool coordinates = true;   ///< observation ends with (x, y)
  bool obstacles = false;    ///< obstacles along the demo in every episode
  double view_length = 5.0;  ///< l: ray length (diagonals l·√2); paper: 1.5 for coord/noobs
  double goal_radius = 0.5;  ///< success when the new position is this close to the goal
  double reward = 1.0;       ///< c: +c on success, -c on death, 0 otherwise
  /// Truncation after ⌈factor · T_demo⌉ + margin steps; factor 0: a fixed limit of margin
  /// steps, whatever the demo's length (the paper's 50, the reference's 100).
  double time_limit_factor = 1.5;
  int time_limit_margin = 10;
  int record_time_limit = 1000;  ///< time limit when there is no demo (recording the expert)
  ObstacleOptions obstacle;
  // Task generation (the suite's demos); before 0.2 these were suite.goal_offset and
  // suite.max_goal_distance.
  double goal_offset = 0.5;  ///< goals: a cell centre + U(±goal_offset)² (keeps walls away)
  /// Goal cells at most this many passages from the start square (0: any cell). 20 keeps demos
  /// near 40 steps (2 per cell), as the paper's 50-step horizon and the reference's T = 40 imply.
  int max_goal_distance = 20;
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(MazeOptions, cells, cell_size, coordinates,
                                                obstacles, view_length, goal_radius, reward,
                                                time_limit_factor, time_limit_margin,
                                                record_time_limit, obstacle, goal_offset,
                                                max_goal_distance)

/// Checks every option's range; an Error names the key (e.g. "maze.obstacle.far_side").
void validate(const MazeOptions& o);
}  // namespace itorl::envs
