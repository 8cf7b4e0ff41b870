#include "envs/maze/maze_expert.h"

#include <algorithm>
#include <climits>
#include <cmath>

namespace itorl::envs {
namespace {

// Appends moves of at most 1 per axis from `from` to `to` along one axis, returning `to`.
void move_axis(std::vector<Eigen::Vector2d>& out, Eigen::Vector2d& at, const Eigen::Vector2d& to,
               int axis) {
  double remaining = to[axis] - at[axis];
  while (std::abs(remaining) > 1e-9) {
    const double step = std::clamp(remaining, -1.0, 1.0);
    Eigen::Vector2d a(0, 0);
    a[axis] = step;
    out.push_back(a);
    at[axis] += step;
    remaining = to[axis] - at[axis];
  }
  at[axis] = to[axis];
}

}  // namespace

std::vector<Eigen::Vector2d> maze_expert_actions(const MazeLayout& layout,
                                                 const Eigen::Vector2d& start,
                                                 const Eigen::Vector2d& goal) {
  const int goal_cell = layout.cell_at(goal);
  const std::vector<int> to_goal = layout.distances(goal_cell);

  // Candidate start cells: those whose closed square contains the start (up to 4 at a corner).
  // Only cells joined to the one containing it by a passage (or the open centre) qualify.
  const int home = layout.cell_at(start);
  int best = home;
  const double eps = 1e-9, s = layout.cell_size();
  for (double dx : {-eps, eps})
    for (double dy : {-eps, eps}) {
      const int c = layout.cell_at(start + Eigen::Vector2d(dx, dy));
      const Eigen::Vector2d centre = layout.cell_center(c);
      const bool inside = std::abs(start.x() - centre.x()) <= s / 2 + eps &&
                          std::abs(start.y() - centre.y()) <= s / 2 + eps;
      const auto around = layout.neighbours(home);
      const bool joined = c == home || (layout.is_center(c) && layout.is_center(home)) ||
                          std::find(around.begin(), around.end(), c) != around.end();
      if (inside && joined && to_goal[static_cast<size_t>(c)] >= 0 &&
          to_goal[static_cast<size_t>(c)] < to_goal[static_cast<size_t>(best)])
        best = c;
    }

  std::vector<Eigen::Vector2d> actions;
  Eigen::Vector2d at = start;
  const Eigen::Vector2d first = layout.cell_center(best);
  move_axis(actions, at, first, 0);
  move_axis(actions, at, first, 1);
  for (int c : layout.path(best, goal_cell)) {
    const Eigen::Vector2d centre = layout.cell_center(c);
    move_axis(actions, at, centre, 0);  // neighbours differ in one axis only
    move_axis(actions, at, centre, 1);
  }
  // Last leg inside the goal cell: straight, in moves clipped to [-1, 1] per axis.
  while ((goal - at).norm() > 1e-9) {
    const Eigen::Vector2d d = goal - at;
    const double scale = std::max({1.0, std::abs(d.x()), std::abs(d.y())});
    actions.push_back(d / scale);
    at += d / scale;
  }
  return actions;
}

}  // namespace itorl::envs
