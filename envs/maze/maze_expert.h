#pragma once
// The maze expert: the shortest path on the cell graph, turned into axis-aligned unit moves.

#include <vector>

#include <Eigen/Core>

#include "envs/maze/maze_layout.h"

namespace itorl::envs {

/// The expert's actions from `start` to `goal` in the obstacle-free `layout`: to the centre of
/// the start cell (x first, then y), from cell centre to cell centre along the shortest path in
/// moves of at most 1 per axis, then straight to the goal in clipped moves. At a point shared by
/// several open cells (the start (0, 0) is the corner of the four centre cells) it leaves
/// through the one nearest the goal. Every move stays inside open cells, so it never crosses a
/// wall.
std::vector<Eigen::Vector2d> maze_expert_actions(const MazeLayout& layout,
                                                 const Eigen::Vector2d& start,
                                                 const Eigen::Vector2d& goal);

}  // namespace itorl::envs
