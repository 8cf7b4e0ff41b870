#pragma once
// The control domain's experts. Reacher's is scripted: the target's joint angles by analytic
// inverse kinematics, reached with a joint PD controller (FACTS.md: 99.9 % of episodes within
// 1 cm). Pusher has no scripted expert known to work (an operational-space prototype reached
// 12-16 %); its expert is a policy trained by plain SAC with the goal revealed, loaded by the
// learning layer through envs/policy_expert.h and acting as a ControlExpert
// (control_policy_expert, control_suite.h).

#include <Eigen/Core>

#include <memory>

#include "envs/control/control_env.h"

namespace itorl::envs {

/// An expert acting on a control env with everything revealed: it may read the env's goal and
/// full state. act() returns an action inside the env's bounds.
class ControlExpert {
 public:
  virtual ~ControlExpert() = default;
  /// Called at the start of each episode, after env.reset().
  virtual void begin(const ControlEnv& env) { (void)env; }
  virtual Eigen::VectorXf act(const ControlEnv& env) = 0;
  /// True for an "expert" whose episodes are kept whether they succeed or not (RandomActions:
  /// demo files that only carry tasks).
  virtual bool keeps_failures() const { return false; }
};

/// Uniform random actions inside the env's bounds, from a seed: not an expert but a task carrier.
/// The demo file a plain-RL run (method sac, train.starts env) needs before any expert exists
/// (`control.pusher_expert=random`): its tasks are evaluation's, its episodes are not imitated.
class RandomActions : public ControlExpert {
 public:
  explicit RandomActions(uint64_t seed) : state_(seed) {}
  Eigen::VectorXf act(const ControlEnv& env) override;
  bool keeps_failures() const override { return true; }

 private:
  uint64_t state_;
};

/// Reacher: IK (links 0.1 and 0.11 m; the elbow branch nearer the arm's current angle) and joint
/// PD, u = Kp (q* − q) − Kd q̇ (joint 0's error wrapped to [-π, π]), clipped to [-1, 1].
class ReacherExpert : public ControlExpert {
 public:
  static constexpr double kKp = 0.25, kKd = 0.045;
  Eigen::VectorXf act(const ControlEnv& env) override;
};

/// The joint angles (q0, q1) that put Reacher's fingertip at `target` (x, y), the elbow branch
/// nearer `current_q1`; a target out of reach is approached along its ray.
Eigen::Vector2d reacher_inverse_kinematics(const Eigen::Vector2d& target, double current_q1);

}  // namespace itorl::envs
