#include "envs/control/control_env.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>

#include "core/canvas.h"
#include "core/error.h"
#include "core/rng.h"
#include "envs/control/control_models.h"

namespace itorl::envs {
namespace {

constexpr double kDecimetres = 10.0;  // features and ω in decimetres, as the manipulation domain's
constexpr int kPusherArm = 7;  // Pusher's arm joints: qpos 0-6; object y, x: 7, 8; goal 9, 10

}  // namespace

const char* control_kind_name(ControlKind kind) {
  return kind == ControlKind::kReacher ? "reacher" : "pusher";
}

std::shared_ptr<const MujocoModel> control_model(ControlKind kind) {
  // Compiled once per process (mj_loadXML holds a global lock anyway) and shared read-only.
  static std::once_flag once[2];
  static std::shared_ptr<const MujocoModel> models[2];
  const int k = kind == ControlKind::kReacher ? 0 : 1;
  std::call_once(once[k], [&] {
    models[k] = kind == ControlKind::kReacher
                    ? std::make_shared<const MujocoModel>(reacher_mjcf(), "control/reacher model")
                    : std::make_shared<const MujocoModel>(pusher_mjcf(), "control/pusher model");
  });
  return models[k];
}

EnvSpec control_spec(ControlKind kind, const ControlOptions& o, const std::string& name) {
  EnvSpec s;
  s.name = name;
  if (kind == ControlKind::kReacher) {
    s.observation_dim = o.reveal_goal ? 10 : 6;
    s.action_dim = 2;
    s.action_low.assign(2, -1.0);
    s.action_high.assign(2, 1.0);
    s.feature_names = {"tip_x", "tip_y"};
    if (o.reacher_velocity_horizon > 0)
      s.feature_names.insert(s.feature_names.end(), {"tip_vx_tau", "tip_vy_tau"});
  } else {
    s.observation_dim = o.reveal_goal ? 23 : 20;
    s.action_dim = 7;
    s.action_low.assign(7, -2.0);
    s.action_high.assign(7, 2.0);
    s.feature_names = {"tip_x", "tip_y", "tip_z", "object_x", "object_y", "object_z"};
  }
  s.feature_dim = static_cast<int>(s.feature_names.size());
  s.task_param_dim = 2;
  return s;
}

ControlEnv::ControlEnv(ControlKind kind, ControlOptions options, std::string name)
    : kind_(kind),
      options_(std::move(options)),
      spec_(control_spec(kind, options_,
                         name.empty() ? std::string("control/") + control_kind_name(kind) : name)),
      sim_(control_model(kind)) {
  validate(options_);
  const MujocoModel& m = sim_.model();
  if (kind_ == ControlKind::kReacher) {
    tip_body_ = m.body("fingertip");
    target_body_ = m.body("target");
  } else {
    tip_body_ = m.body("tips_arm");
    object_body_ = m.body("object");
    goal_body_ = m.body("goal");
  }
  task_param_.assign(2, 0.0f);
}

void ControlEnv::place_goal(Eigen::VectorXd& qpos) const {
  if (kind_ == ControlKind::kReacher) {
    qpos[2] = goal_.x();
    qpos[3] = goal_.y();
  } else {
    qpos[9] = goal_.y() - kPusherCentreY;
    qpos[10] = goal_.x() - kPusherCentreX;
  }
}

void ControlEnv::draw_task(uint64_t seed, std::vector<double>& start, Eigen::Vector2d& goal) const {
  // Gymnasium v5's reset_model, draw for draw (its order of draws; numpy's generator is not
  // reproduced, its distributions are).
  core::Rng rng(seed);
  const int nq = sim_.model().nq(), nv = sim_.model().nv();
  Eigen::VectorXd qpos = Eigen::VectorXd::Zero(nq), qvel(nv);
  if (kind_ == ControlKind::kReacher) {
    for (int i = 0; i < nq; ++i) qpos[i] = rng.uniform(-0.1, 0.1);
    do goal = {rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)};
    while (goal.norm() >= 0.2);
    qpos[2] = goal.x(), qpos[3] = goal.y();
    for (int i = 0; i < nv; ++i) qvel[i] = rng.uniform(-0.005, 0.005);
    qvel[2] = qvel[3] = 0;
  } else {
    Eigen::Vector2d g(0, 0);  // the goal's offset from the centre, (x, y)
    if (!options_.reveal_goal || options_.pusher_random_goal)
      g = {rng.uniform(-options_.pusher_goal_range, options_.pusher_goal_range),
           rng.uniform(-options_.pusher_goal_range, options_.pusher_goal_range)};
    Eigen::Vector2d c;  // the object's offset, (x, y); Gymnasium draws y (its first joint) first
    do {
      const double cy = rng.uniform(-0.3, 0.0), cx = rng.uniform(-0.2, 0.2);
      c = {cx, cy};
    } while ((c - g).norm() <= options_.pusher_min_distance);
    qpos[7] = c.y(), qpos[8] = c.x();
    qpos[9] = g.y(), qpos[10] = g.x();
    for (int i = 0; i < nv; ++i) qvel[i] = rng.uniform(-0.005, 0.005);
    for (int i = nv - 4; i < nv; ++i) qvel[i] = 0;
    goal = {kPusherCentreX + g.x(), kPusherCentreY + g.y()};
  }
  start.assign(qpos.data(), qpos.data() + nq);
  start.insert(start.end(), qvel.data(), qvel.data() + nv);
}

Eigen::VectorXf ControlEnv::reset(const Task& task, uint64_t seed) {
  const core::TaskInfo& info = task.info;
  const int nq = sim_.model().nq(), nv = sim_.model().nv();
  std::vector<double> start = info.start;
  if (info.start.empty() && info.goal.empty() && task.start.empty()) {
    draw_task(seed, start, goal_);  // a Gymnasium episode
  } else {
    if (info.goal.size() != 2)
      throw core::Error("", "task.goal",
                        std::string("a ") + control_kind_name(kind_) +
                            " goal has 2 values (x, y), got " + std::to_string(info.goal.size()));
    goal_ = {info.goal[0], info.goal[1]};
  }
  if (!task.start.empty()) {
    Eigen::VectorXd state = Eigen::Map<const Eigen::VectorXd>(
        task.start.data(), static_cast<Eigen::Index>(task.start.size()));
    sim_.set_state(state, "task.start");
  } else {
    if (start.size() != static_cast<size_t>(nq + nv))
      throw core::Error("", "task.start",
                        std::string("a ") + control_kind_name(kind_) + " start has " +
                            std::to_string(nq + nv) + " values (qpos " + std::to_string(nq) +
                            ", qvel " + std::to_string(nv) + "), got " +
                            std::to_string(start.size()));
    Eigen::VectorXd qpos = Eigen::Map<const Eigen::VectorXd>(start.data(), nq);
    Eigen::VectorXd qvel = Eigen::Map<const Eigen::VectorXd>(start.data() + nq, nv);
    if (task.demo) {  // execution: the world differs from the recording
      core::Rng rng(seed);
      const ControlPerturbation& p = options_.perturbation;
      if (kind_ == ControlKind::kReacher) {
        for (int i = 0; i < 2; ++i) qpos[i] = rng.uniform(-p.arm_noise, p.arm_noise);
      } else {
        qpos[7] += p.object_noise * rng.normal();
        qpos[8] += p.object_noise * rng.normal();
      }
    }
    place_goal(qpos);
    sim_.set_positions(qpos, qvel, "task.start");
  }
  task_param_ = info.task_param.empty()
                    ? std::vector<float>{static_cast<float>(goal_.x() * kDecimetres),
                                         static_cast<float>(goal_.y() * kDecimetres)}
                    : info.task_param;
  steps_ = 0;
  done_ = false;
  time_limit_ = task.time_limit > 0
                    ? task.time_limit
                    : (kind_ == ControlKind::kReacher ? kReacherSteps : kPusherSteps);
  return observation(options_.reveal_goal);
}

Eigen::Vector3d ControlEnv::tip() const { return sim_.body_position(tip_body_); }

Eigen::Vector3d ControlEnv::effector() const {
  return kind_ == ControlKind::kReacher ? tip() : sim_.body_position(object_body_);
}

double ControlEnv::goal_distance() const { return (effector().head<2>() - goal_).norm(); }

Eigen::VectorXf ControlEnv::observation(bool revealed) const {
  const bool reacher = kind_ == ControlKind::kReacher;
  Eigen::VectorXf o(reacher ? (revealed ? 10 : 6) : (revealed ? 23 : 20));
  const Eigen::VectorXd q = sim_.qpos(), v = sim_.qvel();
  int k = 0;
  if (kind_ == ControlKind::kReacher) {
    o[k++] = static_cast<float>(std::cos(q[0]));
    o[k++] = static_cast<float>(std::cos(q[1]));
    o[k++] = static_cast<float>(std::sin(q[0]));
    o[k++] = static_cast<float>(std::sin(q[1]));
    if (revealed) {
      o[k++] = static_cast<float>(q[2]);
      o[k++] = static_cast<float>(q[3]);
    }
    o[k++] = static_cast<float>(v[0]);
    o[k++] = static_cast<float>(v[1]);
    if (revealed) {
      const Eigen::Vector3d d = tip() - sim_.body_position(target_body_);
      o[k++] = static_cast<float>(d.x());
      o[k++] = static_cast<float>(d.y());
    }
  } else {
    for (int i = 0; i < kPusherArm; ++i) o[k++] = static_cast<float>(q[i]);
    for (int i = 0; i < kPusherArm; ++i) o[k++] = static_cast<float>(v[i]);
    const Eigen::Vector3d t = tip(), b = sim_.body_position(object_body_);
    for (int i = 0; i < 3; ++i) o[k++] = static_cast<float>(t[i]);
    for (int i = 0; i < 3; ++i) o[k++] = static_cast<float>(b[i]);
    if (revealed) {
      const Eigen::Vector3d g = sim_.body_position(goal_body_);
      for (int i = 0; i < 3; ++i) o[k++] = static_cast<float>(g[i]);
    }
  }
  return o;
}

StepResult ControlEnv::step(const Eigen::Ref<const Eigen::VectorXf>& action) {
  if (done_) throw core::Error("", "step", "the episode has ended (or never began): call reset()");
  if (action.size() != spec_.action_dim)
    throw core::Error("", "action",
                      "expected " + std::to_string(spec_.action_dim) + " values, got " +
                          std::to_string(action.size()));
  if (!action.allFinite()) throw core::Error("", "action", "non-finite value");
  Eigen::VectorXd a(spec_.action_dim);
  for (int i = 0; i < spec_.action_dim; ++i)
    a[i] = std::clamp<double>(action[i], spec_.action_low[static_cast<size_t>(i)],
                              spec_.action_high[static_cast<size_t>(i)]);
  sim_.step(a, kind_ == ControlKind::kReacher ? kReacherFrameSkip : kPusherFrameSkip);
  StepResult r;
  ++steps_;
  const bool last = steps_ >= time_limit_;
  const bool success =
      goal_distance() <
      (kind_ == ControlKind::kReacher ? options_.reacher_tolerance : options_.pusher_tolerance);
  if (options_.reveal_goal) {  // Gymnasium v5's reward, on the state after the step
    if (kind_ == ControlKind::kReacher) {
      r.reward = -(tip() - sim_.body_position(target_body_)).norm() - a.squaredNorm();
    } else {
      const Eigen::Vector3d object = sim_.body_position(object_body_);
      r.reward = -(object - sim_.body_position(goal_body_)).norm() - 0.1 * a.squaredNorm() -
                 0.5 * (object - tip()).norm();
    }
  } else {
    r.reward = last && success ? options_.reward : 0.0;
  }
  r.info.success = last && success;
  r.truncated = last;
  done_ = last;
  r.observation = observation(options_.reveal_goal);
  return r;
}

Eigen::VectorXf ControlEnv::features() const {
  Eigen::VectorXf f(spec_.feature_dim);
  const Eigen::Vector3d t = tip();
  if (kind_ == ControlKind::kReacher) {
    f[0] = static_cast<float>(t.x() * kDecimetres);
    f[1] = static_cast<float>(t.y() * kDecimetres);
    if (spec_.feature_dim == 4) {
      // The fingertip's velocity J(q) q̇ of the two-link arm.
      const Eigen::VectorXd q = sim_.qpos(), v = sim_.qvel();
      const double a = q[0] + q[1], w = v[0] + v[1],
                   k = options_.reacher_velocity_horizon * kDecimetres;
      f[2] = static_cast<float>(
          k * (-kReacherLink0 * std::sin(q[0]) * v[0] - kReacherLink1 * std::sin(a) * w));
      f[3] = static_cast<float>(
          k * (kReacherLink0 * std::cos(q[0]) * v[0] + kReacherLink1 * std::cos(a) * w));
    }
  } else {
    const Eigen::Vector3d b = sim_.body_position(object_body_);
    for (int i = 0; i < 3; ++i) {
      f[i] = static_cast<float>(t[i] * kDecimetres);
      f[3 + i] = static_cast<float>(b[i] * kDecimetres);
    }
  }
  return f;
}

std::vector<double> ControlEnv::start_state(const core::Demo& demo, int step, double noise,
                                            core::Rng& rng) const {
  if (demo.env_states.cols() != sim_.state_size())
    throw core::Error("", "env_states",
                      std::string("a ") + control_kind_name(kind_) +
                          " demo carries its simulation states (" +
                          std::to_string(sim_.state_size()) + " columns: qpos, qvel, warm start)" +
                          ", this one has " + std::to_string(demo.env_states.cols()));
  if (step < 0 || step >= demo.env_states.rows())
    throw core::Error("", "step", "demo step " + std::to_string(step) + " out of range");
  const auto row = demo.env_states.row(step);
  std::vector<double> state(row.data(), row.data() + row.size());
  if (noise > 0) {
    // The execution perturbation (reset's), scaled: Reacher's arm angles (at the demo's first
    // step redrawn as at execution, later moved by as much), Pusher's object (never held, so a
    // moved object is a consistent world; contacts resolve any overlap with the arm).
    const double scale = noise / kStartNoiseUnit;
    const ControlPerturbation& p = options_.perturbation;
    if (kind_ == ControlKind::kReacher) {
      for (size_t i = 0; i < 2; ++i) {
        const double d = rng.uniform(-p.arm_noise, p.arm_noise) * scale;
        state[i] = step == 0 ? d : state[i] + d;
      }
    } else {
      state[7] += p.object_noise * scale * rng.normal();
      state[8] += p.object_noise * scale * rng.normal();
    }
  }
  return state;
}

std::string ControlEnv::summary() const {
  char text[64];
  std::snprintf(text, sizeof(text), "goal (%.2f, %.2f)", goal_.x(), goal_.y());
  return text;
}

void ControlEnv::render(core::Canvas& canvas) const {
  const core::Color arm{0.0, 0.4, 0.6, 1}, target{0.9, 0.2, 0.2, 1};
  if (kind_ == ControlKind::kReacher) {
    canvas.rect({-0.3, -0.3, 0.3, 0.3}, {0.93, 0.93, 0.93, 1}, core::colors::kGray);
    const Eigen::VectorXd q = sim_.qpos();
    const Eigen::Vector2d elbow(kReacherLink0 * std::cos(q[0]), kReacherLink0 * std::sin(q[0]));
    const Eigen::Vector3d t = tip();
    canvas.polyline({{0, 0}, {elbow.x(), elbow.y()}, {t.x(), t.y()}}, arm, 4.0);
    canvas.circle({t.x(), t.y()}, 4.0, {0.0, 0.8, 0.6, 1});
    canvas.circle({goal_.x(), goal_.y()}, 4.0, target);
  } else {
    canvas.rect({-0.1, -0.7, 1.0, 0.4}, {0.93, 0.9, 0.84, 1}, core::colors::kGray);
    canvas.circle({goal_.x(), goal_.y()}, 8.0, target);
    const Eigen::Vector3d b = sim_.body_position(object_body_), t = tip();
    canvas.circle({b.x(), b.y()}, 6.0, core::colors::kBlack);
    canvas.line({0, -0.6}, {t.x(), t.y()}, arm, 3.0);
    canvas.circle({t.x(), t.y()}, 3.0, arm);
  }
}

}  // namespace itorl::envs
