#pragma once
// envs::ManipWorld: the table-top scene in ODE 0.16 (double precision). No ODE type in this header.
//
// The table is a static box whose top is z = 0, centred on the origin. The objects are cubes on
// it. The gripper is a kinematic palm (a 2 × 10 × 2 cm box: it follows its commanded velocity
// exactly and nothing pushes it back) with two 50 g finger plates moving as a parallel jaw along
// y: finger 1 slides on finger 0, driven by a velocity motor whose force limit is the squeeze
// (ManipOptions::finger_force), and finger 0 slides on the palm, driven by a stiff servo that
// keeps the pair centred under the palm.
// Contacts use ODE's friction pyramid (dContactApprox1): with the default force-limit friction a
// grasped cube slips out (FACTS.md). Every physics step is dWorldStep, which draws no random
// numbers, so a world is a pure function of its state and its commands.
//
// One world is one simulation and is not thread-safe; ODE's per-thread collision data is
// allocated for every thread that steps or builds a world (ensure_ode_thread()).

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <vector>

#include "envs/manip/manip_options.h"

namespace itorl::envs {

/// Initialises ODE once per process (and its handlers: messages counted, errors reported as
/// itorl's) and its per-thread data once per calling thread.
void ensure_ode_thread();
/// How many warnings ODE's solver has given in this process (it recovers from each).
int64_t ode_solver_messages();

/// The most objects a world holds (ManipOptions::objects): every pair fits one 64-bit mask.
constexpr int kManipMaxObjects = 8;
static_assert(kManipMaxObjects * kManipMaxObjects <= 64, "ManipContacts::object_pairs");

/// What happened during one env step of the world.
struct ManipContacts {
  std::vector<bool> gripper_touched;  ///< (objects) an object touched the palm or a finger
  /// Bit kManipMaxObjects i + j: objects i and j touched (symmetric).
  uint64_t object_pairs = 0;
  static uint64_t pair_bit(int i, int j) { return uint64_t{1} << (kManipMaxObjects * i + j); }
  bool touched(int i, int j) const { return (object_pairs & pair_bit(i, j)) != 0; }
};

class ManipWorld {
 public:
  /// Palm limits: x and y over the table, z from just above the table (the fingertips 5 mm over
  /// it) to 30 cm.
  static constexpr double kPalmMinZ = 0.055, kPalmMaxZ = 0.30;
  /// Finger plates: 2 × 1 × 4 cm, centred 3 cm below the palm's centre; their centres are
  /// kFingerOpen from the palm's along y when open (an 8 cm gap between them) and kFingerClosed
  /// when closed on nothing.
  static constexpr double kFingerOpen = 0.045, kFingerClosed = 0.006, kFingerDrop = 0.03;
  /// The fingers' height (z extent), and half the palm's and fingers' extent along x.
  static constexpr double kFingerHeight = 0.04, kPalmHalfX = 0.01;
  /// Half the gripper's extent along y with the fingers open (the palm's 10 cm, the same).
  static constexpr double kGripperHalfY = 0.05;
  /// The palm's height above a grasped object's centre when the expert grasps it.
  static constexpr double kGraspHeight = 0.035;

  explicit ManipWorld(const ManipOptions& options);
  ~ManipWorld();
  ManipWorld(const ManipWorld&) = delete;
  ManipWorld& operator=(const ManipWorld&) = delete;

  /// Places the palm at `palm` with the fingers open, and object i's centre at objects[i]
  /// (upright, at rest; z = half the size: on the table).
  void reset(const Eigen::Vector3d& palm, const std::vector<Eigen::Vector2d>& objects);
  /// Moves the palm by `delta` (clamped to the palm limits) over one control period, the fingers
  /// opening (open) or closing; returns which objects the gripper touched.
  ManipContacts advance(const Eigen::Vector3d& delta, bool open);

  int objects() const { return options_.objects; }
  Eigen::Vector3d palm() const;
  Eigen::Vector3d object(int i) const;
  /// The fingers' centres relative to the palm along y: (+y finger, -y finger).
  Eigen::Vector2d finger_offsets() const;
  /// The speed of object i (m/s).
  double object_speed(int i) const;
  /// Clamps a palm position to the palm limits.
  Eigen::Vector3d clamp_palm(const Eigen::Vector3d& p) const;

  /// The full state: palm position (3), then per finger and per object position (3), quaternion
  /// (4), linear (3) and angular velocity (3). Restoring it and stepping on gives what the
  /// original world gave, bit for bit.
  std::vector<double> state() const;
  /// Its width for this world's object count.
  int state_size() const;
  /// Restores a state(); an Error naming `what` if its width is wrong or a value is not finite.
  void set_state(const std::vector<double>& state, const char* what = "env_states");

  const ManipOptions& options() const { return options_; }

 private:
  struct Ode;
  ManipOptions options_;
  std::unique_ptr<Ode> ode_;
};

}  // namespace itorl::envs
