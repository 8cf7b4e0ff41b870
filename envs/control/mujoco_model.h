#pragma once
// envs::MujocoModel and envs::MujocoSim: MuJoCo 2.2 (Debian's libmujoco-dev) behind two small
// types. No MuJoCo header here: a user of the control domain compiles without it.
//
// A MujocoModel is an MJCF document compiled once; it is read-only and shared by every env of a
// suite. A MujocoSim is one simulation of it (its own mjData: MuJoCo's rule is one mjData per
// thread). What FACTS.md measured of MuJoCo 2.2.2, and what is done about it here:
// - models load from memory through a VFS allocated on the heap (an mjVFS is about 2 MB), freed
//   with mj_deleteVFS (mj_deleteFileVFS loops forever unless its file is the last one);
// - MuJoCo's default error handler prints, waits for a key and calls exit(1): the handlers
//   installed here (ensure_mujoco_handlers) turn an error into a core::Error and count warnings.

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>

struct mjModel_;
struct mjData_;

namespace itorl::envs {

/// Installs MuJoCo's error and warning handlers once per process: an error throws a core::Error
/// ("mujoco": the message), a warning is counted (mujoco_warnings()).
void ensure_mujoco_handlers();
/// How many warnings MuJoCo has given in this process.
int64_t mujoco_warnings();

class MujocoModel {
 public:
  /// Compiles the MJCF document `xml`; `name` names it in errors. An Error naming `name` with
  /// MuJoCo's message if it does not compile.
  MujocoModel(const std::string& xml, const std::string& name);
  ~MujocoModel();
  MujocoModel(const MujocoModel&) = delete;
  MujocoModel& operator=(const MujocoModel&) = delete;

  const mjModel_* get() const { return model_; }
  const std::string& name() const { return name_; }
  int nq() const;
  int nv() const;
  int nu() const;
  /// Seconds per physics step.
  double timestep() const;
  /// The id of body / joint / site `name`; an Error naming the model if it has none.
  int body(const std::string& name) const;
  int joint(const std::string& name) const;
  /// qpos address of joint `id`.
  int joint_qpos(int id) const;
  int joint_dof(int id) const;
  /// A joint's range (its limits if limited, else ±infinity).
  Eigen::Vector2d joint_range(int id) const;
  /// An actuator's control range (its limits if ctrllimited, else ±infinity).
  Eigen::Vector2d control_range(int actuator) const;

 private:
  mjModel_* model_ = nullptr;
  std::string name_;
};

class MujocoSim {
 public:
  explicit MujocoSim(std::shared_ptr<const MujocoModel> model);
  ~MujocoSim();
  MujocoSim(const MujocoSim&) = delete;
  MujocoSim& operator=(const MujocoSim&) = delete;

  const MujocoModel& model() const { return *model_; }
  /// Starts from qpos and qvel (the rest of the state at the model's defaults: time 0, no
  /// control, no solver warm start) and runs mj_forward, so positions are current. An Error
  /// naming `what` if a width is wrong or a value is not finite.
  void set_positions(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel,
                     const char* what = "qpos/qvel");
  /// The full state: qpos (nq), qvel (nv) and the solver's warm start (nv). Restoring it and
  /// stepping on gives what the original simulation gave, bit for bit.
  Eigen::VectorXd state() const;
  int state_size() const;
  /// Restores a state(); an Error naming `what` if its width is wrong or a value is not finite.
  void set_state(const Eigen::VectorXd& state, const char* what = "env_states");
  /// `substeps` physics steps under control `ctrl` (nu values, applied as given: the model clamps
  /// them to its control ranges). Positions read afterwards are those of the last step's forward
  /// pass, as Gymnasium reads them.
  void step(const Eigen::VectorXd& ctrl, int substeps);

  Eigen::VectorXd qpos() const;
  Eigen::VectorXd qvel() const;
  /// Body `id`'s frame origin in world coordinates (xpos: Gymnasium's "body position").
  Eigen::Vector3d body_position(int id) const;
  double time() const;

 private:
  std::shared_ptr<const MujocoModel> model_;
  mjData_* data_ = nullptr;
};

}  // namespace itorl::envs
