#include "envs/control/mujoco_model.h"

#include <mujoco/mujoco.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>

#include "core/error.h"

namespace itorl::envs {
namespace {

std::atomic<int64_t> warnings{0};

// MuJoCo calls these instead of printing, waiting on getchar() and calling exit(1). The error
// handler must not return (MuJoCo's state is undefined after an error); it throws, and the
// exception unwinds through MuJoCo's C frames (built with unwind tables) to the caller, which
// drops the simulation it was stepping.
void throw_error(const char* message) {
  throw core::Error("", "mujoco", std::string("MuJoCo: ") + message);
}
void count_warning(const char*) { ++warnings; }

void check_finite(const Eigen::VectorXd& v, const char* what) {
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      throw core::Error("", what, "value " + std::to_string(i) + " is not finite");
}

}  // namespace

void ensure_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = &throw_error;
    mju_user_warning = &count_warning;
  });
}

int64_t mujoco_warnings() { return warnings.load(); }

MujocoModel::MujocoModel(const std::string& xml, const std::string& name) : name_(name) {
  ensure_mujoco_handlers();
  // An mjVFS is about 2 MB: on the heap. One file; mj_deleteVFS frees it.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* file = "model.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), file, static_cast<int>(xml.size())) != 0)
    throw core::Error(name, "model", "MuJoCo could not make room for the model text");
  const int index = mj_findFileVFS(vfs.get(), file);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1000] = {0};
  try {
    model_ = mj_loadXML(file, vfs.get(), error, sizeof(error));
  } catch (...) {
    mj_deleteVFS(vfs.get());
    throw;
  }
  mj_deleteVFS(vfs.get());
  if (!model_)
    throw core::Error(name, "model",
                      std::string("MuJoCo did not compile it: ") + (error[0] ? error : "?"));
}

MujocoModel::~MujocoModel() {
  if (model_) mj_deleteModel(model_);
}

int MujocoModel::nq() const { return model_->nq; }
int MujocoModel::nv() const { return model_->nv; }
int MujocoModel::nu() const { return model_->nu; }
double MujocoModel::timestep() const { return model_->opt.timestep; }

int MujocoModel::body(const std::string& name) const {
  const int id = mj_name2id(model_, mjOBJ_BODY, name.c_str());
  if (id < 0) throw core::Error(name_, "model", "has no body '" + name + "'");
  return id;
}

int MujocoModel::joint(const std::string& name) const {
  const int id = mj_name2id(model_, mjOBJ_JOINT, name.c_str());
  if (id < 0) throw core::Error(name_, "model", "has no joint '" + name + "'");
  return id;
}

int MujocoModel::joint_qpos(int id) const { return model_->jnt_qposadr[id]; }
int MujocoModel::joint_dof(int id) const { return model_->jnt_dofadr[id]; }

Eigen::Vector2d MujocoModel::joint_range(int id) const {
  const double inf = std::numeric_limits<double>::infinity();
  if (!model_->jnt_limited[id]) return {-inf, inf};
  return {model_->jnt_range[2 * id], model_->jnt_range[2 * id + 1]};
}

Eigen::Vector2d MujocoModel::control_range(int actuator) const {
  const double inf = std::numeric_limits<double>::infinity();
  if (!model_->actuator_ctrllimited[actuator]) return {-inf, inf};
  return {model_->actuator_ctrlrange[2 * actuator], model_->actuator_ctrlrange[2 * actuator + 1]};
}

MujocoSim::MujocoSim(std::shared_ptr<const MujocoModel> model) : model_(std::move(model)) {
  ensure_mujoco_handlers();
  data_ = mj_makeData(model_->get());
  if (!data_) throw core::Error(model_->name(), "model", "MuJoCo could not allocate its data");
}

MujocoSim::~MujocoSim() {
  if (data_) mj_deleteData(data_);
}

void MujocoSim::set_positions(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel,
                              const char* what) {
  const mjModel* m = model_->get();
  if (qpos.size() != m->nq || qvel.size() != m->nv)
    throw core::Error("", what,
                      "expected " + std::to_string(m->nq) + " positions and " +
                          std::to_string(m->nv) + " velocities, got " +
                          std::to_string(qpos.size()) + " and " + std::to_string(qvel.size()));
  check_finite(qpos, what);
  check_finite(qvel, what);
  mj_resetData(m, data_);
  for (int i = 0; i < m->nq; ++i) data_->qpos[i] = qpos[i];
  for (int i = 0; i < m->nv; ++i) data_->qvel[i] = qvel[i];
  mj_forward(m, data_);
}

int MujocoSim::state_size() const { return model_->nq() + 2 * model_->nv(); }

Eigen::VectorXd MujocoSim::state() const {
  const mjModel* m = model_->get();
  Eigen::VectorXd s(state_size());
  for (int i = 0; i < m->nq; ++i) s[i] = data_->qpos[i];
  for (int i = 0; i < m->nv; ++i) {
    s[m->nq + i] = data_->qvel[i];
    s[m->nq + m->nv + i] = data_->qacc_warmstart[i];
  }
  return s;
}

void MujocoSim::set_state(const Eigen::VectorXd& state, const char* what) {
  const mjModel* m = model_->get();
  if (state.size() != state_size())
    throw core::Error("", what,
                      "expected " + std::to_string(state_size()) + " values (qpos " +
                          std::to_string(m->nq) + ", qvel and warm start " + std::to_string(m->nv) +
                          " each), got " + std::to_string(state.size()));
  check_finite(state, what);
  mj_resetData(m, data_);
  for (int i = 0; i < m->nq; ++i) data_->qpos[i] = state[i];
  for (int i = 0; i < m->nv; ++i) {
    data_->qvel[i] = state[m->nq + i];
    data_->qacc_warmstart[i] = state[m->nq + m->nv + i];
  }
  mj_forward(m, data_);
}

void MujocoSim::step(const Eigen::VectorXd& ctrl, int substeps) {
  const mjModel* m = model_->get();
  if (ctrl.size() != m->nu)
    throw core::Error(
        "", "action",
        "expected " + std::to_string(m->nu) + " controls, got " + std::to_string(ctrl.size()));
  for (int i = 0; i < m->nu; ++i) data_->ctrl[i] = ctrl[i];
  for (int k = 0; k < substeps; ++k) mj_step(m, data_);
  // mj_step leaves the body positions of the state before its last integration (Gymnasium
  // reads them so, a substep behind). They are brought to the state reached, so that what an
  // env reports is a function of its state alone: a demo state restored (set_state, then
  // mj_forward) reports what was recorded at it. The dynamics are not touched (the next
  // mj_step recomputes everything); Pusher's positions move by about 0.1 mm.
  mj_kinematics(m, data_);
}

Eigen::VectorXd MujocoSim::qpos() const {
  return Eigen::Map<const Eigen::VectorXd>(data_->qpos, model_->nq());
}

Eigen::VectorXd MujocoSim::qvel() const {
  return Eigen::Map<const Eigen::VectorXd>(data_->qvel, model_->nv());
}

Eigen::Vector3d MujocoSim::body_position(int id) const {
  return Eigen::Map<const Eigen::Vector3d>(data_->xpos + 3 * id);
}

double MujocoSim::time() const { return data_->time; }

}  // namespace itorl::envs
