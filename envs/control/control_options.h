#pragma once
// envs::ControlOptions: the control domain's settings (config section "control"): Gymnasium v5's
// Reacher and Pusher as imitator-learning tasks (paper Sec. 5.6, App. D.3) on MuJoCo.

#include <string>

#include <nlohmann/json.hpp>

namespace itorl::envs {

/// How the world at execution differs from the demonstration: applied when an episode starts at
/// the beginning of a demo's task (task.demo set, no restored state); never when recording.
struct ControlPerturbation {
  double arm_noise = 0.1;      ///< Reacher: the arm's start angles redrawn, U(±this) rad
  double object_noise = 0.01;  ///< Pusher: the object's start moved by N(0, σ²) on x and y (m)
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ControlPerturbation, arm_noise, object_noise)

struct ControlOptions {
  /// false: the imitator-learning task (the goal hidden from the observation; ω carries it).
  /// true: Gymnasium v5's observation, reward and reset exactly (Reacher 10, Pusher 23 values).
  bool reveal_goal = false;
  /// With reveal_goal, Pusher's goal is Gymnasium's fixed point; with this also true it is drawn
  /// per episode from the task region, as the hidden-goal tasks draw it (training the expert).
  bool pusher_random_goal = false;
  double reward = 1.0;              ///< c: +c at the last step if the task succeeded (hidden goal)
  double reacher_tolerance = 0.02;  ///< success: the fingertip this close to the target (m)
  double pusher_tolerance = 0.05;   ///< success: the object's centre this close to the goal (m)
  double pusher_goal_range = 0.10;  ///< hidden goal: U(±this)² around Gymnasium's fixed goal (m)
  double pusher_min_distance = 0.17;  ///< the object starts at least this far from the goal (m)
  /// Reacher: τ > 0 adds the fingertip's velocity times τ (where it carries the tip in τ s, in
  /// decimetres) to R_Itor's features, so that standing still on the demo's path, short of its
  /// end, is far from every demo state; 0: the fingertip's position only.
  double reacher_velocity_horizon = 0.0;
  ControlPerturbation perturbation;
  /// Pusher's expert, a policy of method `sac` trained with the goal revealed and drawn
  /// (reveal_goal and pusher_random_goal) whose successful episodes become the demos: "" the
  /// one itorl ships (data/experts/control_pusher); a policy folder (itorl export) or a run
  /// folder; "random": random actions, every episode kept (task carriers for training an expert).
  std::string pusher_expert;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ControlOptions, reveal_goal, pusher_random_goal,
                                                reward, reacher_tolerance, pusher_tolerance,
                                                pusher_goal_range, pusher_min_distance,
                                                reacher_velocity_horizon, perturbation,
                                                pusher_expert)

/// Checks every option's range; an Error names the key (e.g. "control.reacher_tolerance").
void validate(const ControlOptions& o);

}  // namespace itorl::envs
