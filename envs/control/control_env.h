#pragma once
// envs::ControlEnv: Gymnasium v5's Reacher and Pusher on MuJoCo 2.2 (paper Sec. 5.6, App. D.3),
// as imitator-learning tasks whose goal the actor never sees, or (control.reveal_goal) exactly as
// Gymnasium defines them.
//
// Reacher (2 joints; action 2 in [-1, 1]; frame skip 2, 0.02 s per step; 50 steps):
//   revealed (10): cos q0, cos q1, sin q0, sin q1, target x, y, q̇0, q̇1, (fingertip − target) x, y;
//            reward −‖fingertip − target‖ − ‖a‖².
//   hidden (6):    cos q0, cos q1, sin q0, sin q1, q̇0, q̇1.
// Pusher (7 joints; action 7 in [-2, 2]; frame skip 5, 0.05 s per step; 100 steps):
//   revealed (23): qpos 0-6, qvel 0-6, tips_arm x, y, z, object x, y, z, goal x, y, z;
//            reward −‖object − goal‖ − 0.1 ‖a‖² − 0.5 ‖object − tips_arm‖.
//   hidden (20):   the same without the goal (the paper's App. D.3 state).
// Hidden-goal reward: +c at the last step if the task succeeded, else 0 (R_Itor does the rest).
// Success (at the last step): Reacher, the fingertip within 0.02 m of the target; Pusher, the
// object's centre within 0.05 m of the goal (x-y). No episode terminates early.
// Features (R_Itor's space, decimetres): Reacher the fingertip x, y (with
// control.reacher_velocity_horizon τ > 0 also its velocity times τ); Pusher tips_arm and the
// object (x, y, z each). ω: the target (goal) x, y in decimetres.
//
// A task (core::TaskInfo): start = qpos (nq) then qvel (nv), goal = target x, y (world). Reset
// with neither (a Task{}): a Gymnasium episode drawn from the seed. Body positions are read as
// Gymnasium reads them (xpos after the last substep, FACTS.md).

#include <memory>
#include <string>
#include <vector>

#include "envs/control/control_options.h"
#include "envs/control/mujoco_model.h"
#include "envs/env.h"

namespace itorl::envs {

enum class ControlKind { kReacher, kPusher };
/// "reacher" or "pusher".
const char* control_kind_name(ControlKind kind);

/// The compiled model of a kind, shared by every env of the process (read-only).
std::shared_ptr<const MujocoModel> control_model(ControlKind kind);

/// The EnvSpec of a kind under these options.
EnvSpec control_spec(ControlKind kind, const ControlOptions& options, const std::string& name);

class ControlEnv : public Env {
 public:
  /// Gymnasium's episode length and frame skip.
  static constexpr int kReacherSteps = 50, kPusherSteps = 100;
  static constexpr int kReacherFrameSkip = 2, kPusherFrameSkip = 5;
  /// Reacher's links (the MJCF's): joint 0 → joint 1, joint 1 → fingertip (m).
  static constexpr double kReacherLink0 = 0.1, kReacherLink1 = 0.11;
  /// Pusher: where the object's and the goal's slide joints are zero (world x, y).
  static constexpr double kPusherCentreX = 0.45, kPusherCentreY = -0.05;

  ControlEnv(ControlKind kind, ControlOptions options, std::string name = "");

  const EnvSpec& spec() const override { return spec_; }
  Eigen::VectorXf reset(const Task& task, uint64_t seed) override;
  StepResult step(const Eigen::Ref<const Eigen::VectorXf>& action) override;
  Eigen::VectorXf features() const override;
  const std::vector<float>& task_param() const override { return task_param_; }
  int steps() const override { return steps_; }
  /// A top view: the arm's links and tip, the target (Reacher) or the object and goal (Pusher).
  void render(core::Canvas& canvas) const override;
  /// The demo's full simulation state at `step` (its env_states row); with `noise` > 0 perturbed
  /// as reset() perturbs an execution (ControlPerturbation, scaled by noise / kStartNoiseUnit):
  /// Reacher's two arm angles, redrawn at step 0 and moved later; Pusher's object. noise 0:
  /// exactly the demo's state, and no draw from `rng`.
  std::vector<double> start_state(const core::Demo& demo, int step, double noise,
                                  core::Rng& rng) const override;
  std::string summary() const override;

  ControlKind kind() const { return kind_; }
  const MujocoSim& sim() const { return sim_; }
  /// The goal of the current episode (world x, y): Reacher's target, Pusher's goal.
  Eigen::Vector2d goal() const { return goal_; }
  /// The point that must reach the goal: Reacher's fingertip, Pusher's object (world x, y, z).
  Eigen::Vector3d effector() const;
  /// Reacher's fingertip or Pusher's tips_arm (world x, y, z).
  Eigen::Vector3d tip() const;
  /// Distance (x-y) of effector() from the goal.
  double goal_distance() const;
  /// The start (TaskInfo::start: qpos then qvel) and goal of a Gymnasium episode drawn from
  /// `seed`, for these options (Pusher's goal: fixed with reveal_goal, else drawn).
  void draw_task(uint64_t seed, std::vector<double>& start, Eigen::Vector2d& goal) const;
  /// Gymnasium's observation of the current state (the goal revealed: 10 or 23 values), whatever
  /// reveal_goal says: what an expert trained with the goal revealed acts on.
  Eigen::VectorXf revealed_observation() const { return observation(true); }

 private:
  Eigen::VectorXf observation(bool revealed) const;
  void place_goal(Eigen::VectorXd& qpos) const;

  ControlKind kind_;
  ControlOptions options_;
  EnvSpec spec_;
  MujocoSim sim_;
  int tip_body_ = 0, target_body_ = 0, object_body_ = 0, goal_body_ = 0;
  Eigen::Vector2d goal_{0, 0};
  std::vector<float> task_param_;
  int steps_ = 0, time_limit_ = 0;
  bool done_ = true;
};

}  // namespace itorl::envs
