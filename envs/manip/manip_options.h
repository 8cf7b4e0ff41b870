#pragma once
// envs::ManipOptions: the table-top manipulation domain's settings (config section "manip"). The
// paper gives the table (50 cm × 70 cm), the action (Δx, Δy, Δz, Δc) ∈ [-1, 1]⁴, the state and
// the ending reward (App. D.2); everything else is this project's, chosen from what was measured
// of ODE here (../shared/FACTS.md, "ODE grasping").

#include <nlohmann/json.hpp>

namespace itorl::envs {

/// How the world at execution differs from the demonstration (paper Sec. 3: "unexpected changes").
/// Applied when an episode starts at the beginning of a demo's task (task.demo set, no restored
/// state); never when the expert records.
struct ManipPerturbation {
  double object_noise = 0.01;      ///< every object moves by N(0, σ²) on x and y (metres)
  double clutter_move = 0.2;       ///< chance that each object the task does not name is moved
  double clutter_distance = 0.05;  ///< ... by this far, in a random direction (metres)
  /// manip/grasp_blocked only: the chance that a clutter object is moved onto the middle of the
  /// demo's carry path (from the target to the goal point, low over the table), so that
  /// following the demo runs the target into it.
  double block_path = 1.0;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ManipPerturbation, object_noise, clutter_move,
                                                clutter_distance, block_path)

struct ManipOptions {
  // The scene (metres, kilograms, seconds).
  double table_x = 0.50;         ///< table extent along x (paper: 50 cm)
  double table_y = 0.70;         ///< table extent along y (paper: 70 cm)
  int objects = 3;               ///< boxes in every scene (one state size for every task)
  double object_size = 0.04;     ///< cube edge
  double object_mass = 0.1;      ///< cube mass
  double friction = 1.0;         ///< Coulomb μ between a finger and an object
  double object_friction = 0.5;  ///< μ between objects and between an object and the table
  double finger_force = 20.0;    ///< the fingers' squeeze (the slider motors' force limit, N)
  double finger_speed = 0.15;    ///< the fingers' opening and closing speed (m/s)
  // The control.
  double step = 0.02;            ///< palm displacement for a unit action component (2 cm)
  double control_period = 0.05;  ///< seconds per env step
  int substeps = 5;              ///< physics steps per env step (dWorldStep, dt = 0.01 s)
  double hover = 0.12;           ///< palm height of the expert's moves above the objects
  /// manip/grasp_blocked: the palm's height while the expert carries the target to its point
  /// where the way is clear (6.5 cm: the target's bottom 1 cm over the table, below the
  /// clutter's tops); where it is not, the expert carries at `hover`.
  double blocked_carry = 0.065;
  // The tasks.
  double reward = 1.0;              ///< c: +c on success, -c on failure, 0 otherwise
  double target_tolerance = 0.025;  ///< grasp: the object's centre this close to the target
  double stack_tolerance = 0.015;   ///< stack: a block's centre this close above the one below
  double area_half = 0.07;          ///< collect: half the marked square's side
  double time_limit_factor = 1.5;   ///< truncation after factor · T_demo + margin steps
  int time_limit_margin = 20;
  int record_time_limit = 400;  ///< the expert's limit (no demo to scale from)
  ManipPerturbation perturbation;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ManipOptions, table_x, table_y, objects,
                                                object_size, object_mass, friction, object_friction,
                                                finger_force, finger_speed, step, control_period,
                                                substeps, hover, blocked_carry, reward,
                                                target_tolerance, stack_tolerance, area_half,
                                                time_limit_factor, time_limit_margin,
                                                record_time_limit, perturbation)

/// Checks every option's range; an Error names the key (e.g. "manip.step").
void validate(const ManipOptions& o);

}  // namespace itorl::envs
