#pragma once
// The scripted manipulation expert (paper App. D.2: "predefined primitives in sequence"): a plan
// of palm waypoints with the fingers open or closed, from the scene as the episode starts (move
// above an object, descend, close, lift, move, lower, open, rise), followed in moves of at most
// one action unit per axis. In manip/grasp_blocked it carries the target low where the way from
// the target to its point is clear, and over the clutter where it is not.

#include <vector>

#include <Eigen/Core>

#include "envs/manip/manip_env.h"

namespace itorl::envs {

/// One point of the plan: where the palm goes, with the fingers open or closed, and how many
/// steps to stay there once reached (the fingers closing or opening).
struct ManipWaypoint {
  Eigen::Vector3d palm{0, 0, 0};
  bool open = true;
  int hold = 0;
};

/// The expert's plan for the task `env` has just been reset to.
std::vector<ManipWaypoint> manip_expert_plan(const ManipEnv& env);

/// Follows a plan: act() returns the next action, done() once the last waypoint is held.
class ManipExpert {
 public:
  explicit ManipExpert(std::vector<ManipWaypoint> plan) : plan_(std::move(plan)) {}
  /// The action towards the current waypoint from the palm's position.
  Eigen::Vector4f act(const ManipEnv& env);
  bool done() const { return next_ >= plan_.size(); }

 private:
  std::vector<ManipWaypoint> plan_;
  size_t next_ = 0;
  int held_ = 0;
};

/// True if a cube carried low (its bottom below other cubes' tops) in a straight line from `from`
/// to `to` keeps itself and the fingers clear of a cube at `object`.
bool manip_carry_clear(const Eigen::Vector2d& from, const Eigen::Vector2d& to,
                       const Eigen::Vector2d& object, double size);

/// True if the open fingers, descending on a cube at `a`, stay clear of a cube at `b`.
bool manip_fingers_clear(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double size);

}  // namespace itorl::envs
