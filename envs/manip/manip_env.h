#pragma once
// envs::ManipEnv: table-top manipulation (paper Sec. 5.6, App. D.2) on ODE: grasping, stacking and
// collecting boxes with a two-finger gripper.
//
// Action (Δx, Δy, Δz, Δc) ∈ [-1, 1]⁴: the palm moves by step · (Δx, Δy, Δz) over one control
// period (ManipOptions: 2 cm, 0.05 s), clamped to the space over the table; Δc > 0 opens the
// fingers, Δc ≤ 0 closes them. Observation (the paper's): the palm's position (3), every
// object's centre (3 each), the fingers' offsets from the palm along y (2), in metres: 14 values
// with 3 objects. Features (R_Itor's space): the palm and the objects' centres and the mean
// finger offset, in decimetres, so that R_Itor's distance penalty reaches its clip η = 2 about
// 14 cm from the demo. ω (the critics' task parameter): the task kind one-hot (grasp, stack,
// collect), the objects it names one-hot, its target in decimetres.
//
// Reward: +c on success, -c on failure (an object off the table; in grasp, the gripper touching
// another object), 0 otherwise; both end the episode.
// - grasp: object `target` within target_tolerance of the goal point (in the air).
// - stack: object 1 on object 0 and object 2 on object 1, at rest, the gripper off them.
// - collect: every object's centre inside the marked square, on the table, at rest, untouched.
//
// A task (core::TaskInfo) is: start = (palm x, y, z, then x, y of every object), goal = (x, y, z,
// kind, named object): grasp's goal point and object, stack's base position (object 0), collect's
// square centre (named object -1: all). When an episode of a demo's task starts at its beginning
// the world differs from the recording (ManipPerturbation): objects are displaced, clutter moved.
//
// manip/grasp_blocked is grasp with the way blocked at execution: the expert carries the target
// low (ManipOptions::blocked_carry, its bottom 1 cm over the table) along a path the recorded
// world keeps clear, and the world at execution moves a clutter object onto that path
// (ManipPerturbation::block_path). Following the demo runs into it; the target or the
// gripper touching clutter fails. Carrying it over (or around) succeeds.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/canvas.h"
#include "envs/env.h"
#include "envs/manip/manip_options.h"
#include "envs/manip/manip_world.h"

namespace itorl::envs {

/// The suite whose grasp tasks have their way blocked at execution.
inline constexpr char kManipGraspBlocked[] = "manip/grasp_blocked";
/// Its blocker goes onto the carry path (target to goal, x-y) at least kManipBlockerFromTarget
/// from the target (clear of the fingers descending on it) and kManipBlockerFromGoal from the goal
/// (clear of the rise to it), on a path at least kManipBlockedMinPath long at execution; the suite
/// draws paths at least kManipBlockedDrawPath long.
inline constexpr double kManipBlockerFromTarget = 0.1, kManipBlockerFromGoal = 0.08;
inline constexpr double kManipBlockedMinPath = 0.2, kManipBlockedDrawPath = 0.22;

/// The three manipulation tasks, in ω's one-hot order.
enum class ManipKind { kGrasp = 0, kStack = 1, kCollect = 2 };
/// "grasp", "stack", "collect".
const char* manip_kind_name(ManipKind kind);

/// The decoded goal of a task.
struct ManipGoal {
  ManipKind kind = ManipKind::kGrasp;
  Eigen::Vector3d target{0, 0, 0};  ///< grasp: the point; stack: the base; collect: the centre
  int object = 0;                   ///< the object grasp names; -1: every object (collect)
};
/// Reads TaskInfo::goal (5 values); an Error naming "task.goal" otherwise.
ManipGoal manip_goal(const core::TaskInfo& info, int objects);
/// The 5 values of TaskInfo::goal.
std::vector<double> manip_goal_values(const ManipGoal& goal);
/// ω of a task: kind one-hot (3), named objects one-hot (objects), target in decimetres (3).
std::vector<float> manip_task_param(const ManipGoal& goal, int objects);

/// The colour pictures give object i: cyan if the task names it (the paper's Fig. 14), gray if
/// it is clutter.
core::Color manip_object_color(const ManipGoal& goal, int i);

/// The manipulation EnvSpec for these options.
EnvSpec manip_spec(const ManipOptions& options, const std::string& name);

class ManipEnv : public Env {
 public:
  explicit ManipEnv(ManipOptions options, std::string name = "manip");

  const EnvSpec& spec() const override { return spec_; }
  /// Starts `task`: from task.start if given (a full state, as start_state() returns), else from
  /// info.start, perturbed from `seed` when task.demo is set.
  Eigen::VectorXf reset(const Task& task, uint64_t seed) override;
  StepResult step(const Eigen::Ref<const Eigen::VectorXf>& action) override;
  Eigen::VectorXf features() const override;
  const std::vector<float>& task_param() const override { return task_param_; }
  int steps() const override { return steps_; }
  /// A top view of the table, the objects and the target.
  void render(core::Canvas& canvas) const override;
  /// The demo's full world state at `step` (its env_states row); with `noise` > 0 the objects
  /// are displaced as at execution (ManipPerturbation, scaled by noise / kStartNoiseUnit: the
  /// default train.start_noise gives training starts the perturbation of every evaluation start),
  /// where that is physically consistent: objects on the table, at rest, with nothing on them and
  /// the gripper clear. A held or stacked cube stays as the demo has it. noise 0: exactly the
  /// demo's state, and no draw from `rng`.
  std::vector<double> start_state(const core::Demo& demo, int step, double noise,
                                  core::Rng& rng) const override;
  /// "grasp object 0" and the like.
  std::string summary() const override;

  /// The observation of the current state.
  Eigen::VectorXf observation() const;
  const ManipWorld& world() const { return world_; }
  const ManipOptions& options() const { return options_; }
  const ManipGoal& goal() const { return goal_; }
  int time_limit() const { return time_limit_; }
  /// manip/grasp_blocked: the carry path is blocked at execution, and the target touching clutter
  /// fails.
  bool blocked() const { return blocked_; }
  /// Whether the task is done in the current state, without a contact this step (the expert's
  /// check). Failure is judged by step().
  bool succeeded(const ManipContacts& contacts) const;

 private:
  /// An object fell off the table, or (grasp) the gripper touched another object, or
  /// (grasp_blocked) the target did.
  bool failed(const ManipContacts& contacts) const;
  /// Moves the objects' (x, y) as the world at execution differs from the demo (ManipPerturbation
  /// times `scale`) for `goal`'s task; a move `allowed` refuses (if given) is dropped.
  void perturb(std::vector<Eigen::Vector2d>& objects, const ManipGoal& goal, double scale,
               const std::function<bool(int, const Eigen::Vector2d&)>& allowed,
               core::Rng& rng) const;
  /// start_state()'s perturbation of a restored world state (ManipWorld::state()'s layout).
  void perturb_state(std::vector<double>& state, const ManipGoal& goal, double noise,
                     core::Rng& rng) const;

  ManipOptions options_;
  EnvSpec spec_;
  ManipWorld world_;
  ManipGoal goal_;
  std::vector<float> task_param_;
  int steps_ = 0;
  int time_limit_ = 0;
  bool done_ = true;
  bool blocked_ = false;
};

}  // namespace itorl::envs
