#include "envs/manip/manip_env.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "core/canvas.h"
#include "core/error.h"
#include "core/rng.h"

namespace itorl::envs {
namespace {

constexpr double kDecimetres = 10.0;  // features and ω in decimetres
constexpr double kRestSpeed = 0.05;   // m/s: an object slower than this is at rest

}  // namespace

const char* manip_kind_name(ManipKind kind) {
  switch (kind) {
    case ManipKind::kGrasp:
      return "grasp";
    case ManipKind::kStack:
      return "stack";
    case ManipKind::kCollect:
      return "collect";
  }
  return "?";
}

ManipGoal manip_goal(const core::TaskInfo& info, int objects) {
  if (info.goal.size() != 5)
    throw core::Error("", "task.goal",
                      "a manipulation goal has 5 values (x, y, z, kind, object), got " +
                          std::to_string(info.goal.size()));
  ManipGoal g;
  const double kind = info.goal[3], object = info.goal[4];
  if (!(kind == 0 || kind == 1 || kind == 2))
    throw core::Error("", "task.goal", "kind must be 0 (grasp), 1 (stack) or 2 (collect)");
  g.kind = static_cast<ManipKind>(static_cast<int>(kind));
  if (!(object == -1 || (object >= 0 && object < objects && object == std::floor(object))))
    throw core::Error("", "task.goal", "the named object must be -1 or an object's index");
  g.object = static_cast<int>(object);
  g.target = {info.goal[0], info.goal[1], info.goal[2]};
  if (!g.target.allFinite()) throw core::Error("", "task.goal", "the target is not finite");
  return g;
}

std::vector<double> manip_goal_values(const ManipGoal& g) {
  return {g.target.x(), g.target.y(), g.target.z(), static_cast<double>(static_cast<int>(g.kind)),
          static_cast<double>(g.object)};
}

std::vector<float> manip_task_param(const ManipGoal& g, int objects) {
  std::vector<float> w(static_cast<size_t>(3 + objects + 3), 0.0f);
  w[static_cast<size_t>(g.kind)] = 1.0f;
  for (int i = 0; i < objects; ++i)
    if (g.object < 0 || g.object == i || g.kind == ManipKind::kStack)
      w[static_cast<size_t>(3 + i)] = 1.0f;
  for (int k = 0; k < 3; ++k)
    w[static_cast<size_t>(3 + objects + k)] = static_cast<float>(g.target[k] * kDecimetres);
  return w;
}

core::Color manip_object_color(const ManipGoal& goal, int i) {
  const bool named = goal.kind != ManipKind::kGrasp || i == goal.object;
  return named ? core::Color{0.1, 0.75, 0.8, 1} : core::Color{0.6, 0.6, 0.6, 1};
}

EnvSpec manip_spec(const ManipOptions& o, const std::string& name) {
  EnvSpec s;
  s.name = name;
  s.observation_dim = 3 + 3 * o.objects + 2;
  s.action_dim = 4;
  s.action_low = {-1, -1, -1, -1};
  s.action_high = {1, 1, 1, 1};
  s.feature_dim = 3 + 3 * o.objects + 1;
  s.feature_names = {"palm_x", "palm_y", "palm_z"};
  for (int i = 0; i < o.objects; ++i)
    for (const char* axis : {"x", "y", "z"})
      s.feature_names.push_back("object" + std::to_string(i) + "_" + axis);
  s.feature_names.push_back("fingers");
  s.failure = "dead";  // an object off the table, or a grasp touching another object
  s.task_param_dim = 3 + o.objects + 3;
  return s;
}

ManipEnv::ManipEnv(ManipOptions options, std::string name)
    : options_(options),
      spec_(manip_spec(options, name)),
      world_(options),
      blocked_(name == kManipGraspBlocked) {}

void ManipEnv::perturb(std::vector<Eigen::Vector2d>& objects, const ManipGoal& goal, double scale,
                       const std::function<bool(int, const Eigen::Vector2d&)>& allowed,
                       core::Rng& rng) const {
  const ManipPerturbation& p = options_.perturbation;
  const double s = options_.object_size;
  const double hx = options_.table_x / 2 - s, hy = options_.table_y / 2 - s;
  // Object i to `to`, kept on the table; dropped if cubes would start inside one another or
  // `allowed` refuses it.
  const auto move_to = [&](size_t i, Eigen::Vector2d to) {
    to = {std::clamp(to.x(), -hx, hx), std::clamp(to.y(), -hy, hy)};
    for (size_t j = 0; j < objects.size(); ++j)
      if (j != i && (objects[j] - to).lpNorm<Eigen::Infinity>() < 1.2 * s) return;
    if (!allowed || allowed(static_cast<int>(i), to)) objects[i] = to;
  };
  for (size_t i = 0; i < objects.size(); ++i) {
    // Every draw is made, used or not, so that one object's draws never shift another's.
    const double nx = rng.normal() * p.object_noise * scale,
                 ny = rng.normal() * p.object_noise * scale;
    const bool move = rng.uniform() < p.clutter_move;
    const double angle = rng.uniform(0, 2 * M_PI);
    const bool clutter = goal.kind == ManipKind::kGrasp && static_cast<int>(i) != goal.object;
    Eigen::Vector2d to = objects[i] + Eigen::Vector2d(nx, ny);
    if (clutter && move)
      to += p.clutter_distance * scale * Eigen::Vector2d(std::cos(angle), std::sin(angle));
    move_to(i, to);
  }
  if (!blocked_ || goal.kind != ManipKind::kGrasp || objects.size() < 2) return;
  // The way blocked: one clutter object onto the carry path, from the target to the point below
  // the goal, 10 cm or more from the target (clear of the fingers descending on it) and 8 cm or
  // more from the goal (clear of the rise to it). Not on a path too short for both, nor onto the
  // other clutter. A training start's noise scales the chance, not the place.
  const bool block = rng.uniform() < p.block_path * scale;
  const double u = rng.uniform();
  const size_t pick = rng.below(objects.size() - 1);
  const size_t target = static_cast<size_t>(goal.object);
  const size_t which = pick < target ? pick : pick + 1;
  const Eigen::Vector2d from = objects[target], path = goal.target.head<2>() - from;
  if (!block || path.norm() < kManipBlockedMinPath) return;
  const double along =
      kManipBlockerFromTarget + u * (path.norm() - kManipBlockerFromTarget - kManipBlockerFromGoal);
  move_to(which, from + along * path.normalized());
}

Eigen::VectorXf ManipEnv::reset(const Task& task, uint64_t seed) {
  const core::TaskInfo& info = task.info;
  goal_ = manip_goal(info, options_.objects);
  task_param_ =
      info.task_param.empty() ? manip_task_param(goal_, options_.objects) : info.task_param;
  if (task.start.empty()) {
    const size_t want = static_cast<size_t>(3 + 2 * options_.objects);
    if (info.start.size() != want)
      throw core::Error("", "task.start",
                        "a manipulation start has " + std::to_string(want) +
                            " values (palm x, y, z, then x, y per object), got " +
                            std::to_string(info.start.size()));
    std::vector<Eigen::Vector2d> objects;
    for (int i = 0; i < options_.objects; ++i)
      objects.emplace_back(info.start[static_cast<size_t>(3 + 2 * i)],
                           info.start[static_cast<size_t>(4 + 2 * i)]);
    if (task.demo) {
      core::Rng rng(seed);
      perturb(objects, goal_, 1.0, nullptr, rng);
    }
    world_.reset({info.start[0], info.start[1], info.start[2]}, objects);
  } else {
    world_.set_state(task.start, "task.start");
  }
  steps_ = 0;
  done_ = false;
  time_limit_ = episode_time_limit(task, options_.time_limit_factor, options_.time_limit_margin,
                                   options_.record_time_limit);
  return observation();
}

Eigen::VectorXf ManipEnv::observation() const {
  Eigen::VectorXf obs(spec_.observation_dim);
  const Eigen::Vector3d palm = world_.palm();
  for (int k = 0; k < 3; ++k) obs[k] = static_cast<float>(palm[k]);
  for (int i = 0; i < options_.objects; ++i) {
    const Eigen::Vector3d o = world_.object(i);
    for (int k = 0; k < 3; ++k) obs[3 + 3 * i + k] = static_cast<float>(o[k]);
  }
  const Eigen::Vector2d f = world_.finger_offsets();
  obs[3 + 3 * options_.objects] = static_cast<float>(f[0]);
  obs[4 + 3 * options_.objects] = static_cast<float>(f[1]);
  return obs;
}

Eigen::VectorXf ManipEnv::features() const {
  Eigen::VectorXf f(spec_.feature_dim);
  const Eigen::Vector3d palm = world_.palm();
  for (int k = 0; k < 3; ++k) f[k] = static_cast<float>(palm[k] * kDecimetres);
  for (int i = 0; i < options_.objects; ++i) {
    const Eigen::Vector3d o = world_.object(i);
    for (int k = 0; k < 3; ++k) f[3 + 3 * i + k] = static_cast<float>(o[k] * kDecimetres);
  }
  f[3 + 3 * options_.objects] = static_cast<float>(world_.finger_offsets().mean() * kDecimetres);
  return f;
}

bool ManipEnv::failed(const ManipContacts& contacts) const {
  for (int i = 0; i < options_.objects; ++i) {
    // Below the table's top: it went over an edge (a cube on the table has its centre at s / 2).
    if (world_.object(i).z() < 0) return true;
    if (goal_.kind == ManipKind::kGrasp && i != goal_.object &&
        (contacts.gripper_touched[static_cast<size_t>(i)] ||
         (blocked_ && contacts.touched(goal_.object, i))))
      return true;
  }
  return false;
}

bool ManipEnv::succeeded(const ManipContacts& contacts) const {
  const double s = options_.object_size;
  const auto untouched_at_rest = [&](int i) {
    return !contacts.gripper_touched[static_cast<size_t>(i)] && world_.object_speed(i) < kRestSpeed;
  };
  switch (goal_.kind) {
    case ManipKind::kGrasp:
      return (world_.object(goal_.object) - goal_.target).norm() < options_.target_tolerance;
    case ManipKind::kStack:
      for (int i = 1; i < 3; ++i) {
        const Eigen::Vector3d below = world_.object(i - 1), above = world_.object(i);
        const double dz = above.z() - below.z();
        if ((above - below).head<2>().norm() > options_.stack_tolerance || dz < 0.9 * s ||
            dz > 1.1 * s || !untouched_at_rest(i) || !untouched_at_rest(i - 1))
          return false;
      }
      return true;
    case ManipKind::kCollect:
      for (int i = 0; i < options_.objects; ++i) {
        const Eigen::Vector3d o = world_.object(i);
        if ((o.head<2>() - goal_.target.head<2>()).lpNorm<Eigen::Infinity>() > options_.area_half ||
            o.z() > 0.75 * s || !untouched_at_rest(i))
          return false;
      }
      return true;
  }
  return false;
}

StepResult ManipEnv::step(const Eigen::Ref<const Eigen::VectorXf>& action) {
  if (done_) throw core::Error("", "step", "the episode has ended (or never began): call reset()");
  if (action.size() != 4)
    throw core::Error("", "action", "expected 4 values, got " + std::to_string(action.size()));
  if (!action.allFinite()) throw core::Error("", "action", "non-finite value");
  Eigen::Vector4d a;
  for (int k = 0; k < 4; ++k) a[k] = std::clamp<double>(action[k], -1.0, 1.0);
  const ManipContacts contacts = world_.advance(options_.step * a.head<3>(), a[3] > 0);
  StepResult r;
  ++steps_;
  if (failed(contacts)) {
    r.terminated = true;
    r.reward = -options_.reward;
    r.info.failed = true;
  } else if (succeeded(contacts)) {
    r.terminated = true;
    r.reward = options_.reward;
    r.info.success = true;
  }
  if (!r.terminated && steps_ >= time_limit_) r.truncated = true;
  done_ = r.terminated || r.truncated;
  r.observation = observation();
  return r;
}

std::vector<double> ManipEnv::start_state(const core::Demo& demo, int step, double noise,
                                          core::Rng& rng) const {
  if (demo.env_states.cols() != world_.state_size())
    throw core::Error("", "env_states",
                      "a manipulation demo carries its world states (" +
                          std::to_string(world_.state_size()) + " columns with " +
                          std::to_string(options_.objects) + " objects), this one has " +
                          std::to_string(demo.env_states.cols()));
  if (step < 0 || step >= demo.env_states.rows())
    throw core::Error("", "step", "demo step " + std::to_string(step) + " out of range");
  const auto row = demo.env_states.row(step);
  std::vector<double> state(row.data(), row.data() + row.size());
  if (noise > 0) perturb_state(state, manip_goal(demo.task, options_.objects), noise, rng);
  return state;
}

void ManipEnv::perturb_state(std::vector<double>& state, const ManipGoal& goal, double noise,
                             core::Rng& rng) const {
  // ManipWorld::state(): palm (3), finger 0, finger 1, then the objects, 13 values each:
  // position (3), quaternion (4), linear velocity (3), angular velocity (3).
  const int n = options_.objects;
  const double s = options_.object_size;
  const auto body = [&](int b) { return state.data() + 3 + 13 * b; };  // 0, 1: fingers
  const auto object = [&](int i) { return Eigen::Map<const Eigen::Vector3d>(body(2 + i)); };
  const Eigen::Vector3d palm(state[0], state[1], state[2]);
  const double finger_bottom = std::min(body(0)[2], body(1)[2]) - ManipWorld::kFingerHeight / 2;
  // The gripper's footprint (the palm and the open fingers), and the reach of a cube around
  // its centre whatever its yaw, plus 5 mm.
  const double reach = s / std::sqrt(2.0) + 0.005;
  const auto clear_of_gripper = [&](int i, const Eigen::Vector2d& at) {
    if (object(i).z() + s / 2 + 0.005 < finger_bottom) return true;  // the gripper is above it
    return std::abs(at.x() - palm.x()) > ManipWorld::kPalmHalfX + reach ||
           std::abs(at.y() - palm.y()) > ManipWorld::kGripperHalfY + reach;
  };
  // What the world at execution moves, where moving it is physically consistent: an object on
  // the table (not on another, not lifted), at rest, with nothing on it and the gripper clear of
  // it before and after the move. A held or stacked cube stays where the demo has it.
  std::vector<bool> free(static_cast<size_t>(n));
  std::vector<Eigen::Vector2d> objects;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d o = object(i);
    bool carries = false;
    for (int j = 0; j < n; ++j)
      if (j != i && (object(j) - o).head<2>().norm() < s && object(j).z() > o.z() + s / 2)
        carries = true;
    const double speed = Eigen::Map<const Eigen::Vector3d>(body(2 + i) + 7).norm();
    free[static_cast<size_t>(i)] =
        o.z() < 0.75 * s && speed < kRestSpeed && !carries && clear_of_gripper(i, o.head<2>());
    objects.push_back(o.head<2>());
  }
  const auto allowed = [&](int i, const Eigen::Vector2d& to) {
    return free[static_cast<size_t>(i)] && clear_of_gripper(i, to);
  };
  perturb(objects, goal, noise / kStartNoiseUnit, allowed, rng);
  for (int i = 0; i < n; ++i) {
    body(2 + i)[0] = objects[static_cast<size_t>(i)].x();
    body(2 + i)[1] = objects[static_cast<size_t>(i)].y();
  }
}

std::string ManipEnv::summary() const {
  std::string s = manip_kind_name(goal_.kind);
  if (goal_.kind == ManipKind::kGrasp) s += " object " + std::to_string(goal_.object);
  return s;
}

void ManipEnv::render(core::Canvas& canvas) const {
  const double hx = options_.table_x / 2, hy = options_.table_y / 2, h = options_.object_size / 2;
  canvas.rect({-hx, -hy, hx, hy}, {0.93, 0.9, 0.84, 1}, core::colors::kGray);
  if (goal_.kind == ManipKind::kCollect) {
    const double a = options_.area_half;
    const Eigen::Vector3d c = goal_.target;
    canvas.rect({c.x() - a, c.y() - a, c.x() + a, c.y() + a}, {1.0, 0.9, 0.2, 0.6});
  }
  for (int i = 0; i < options_.objects; ++i) {
    const Eigen::Vector3d o = world_.object(i);
    canvas.rect({o.x() - h, o.y() - h, o.x() + h, o.y() + h}, manip_object_color(goal_, i),
                core::colors::kBlack);
  }
  if (goal_.kind == ManipKind::kGrasp)
    canvas.circle({goal_.target.x(), goal_.target.y()}, 5.0, core::colors::kGreen);
  const Eigen::Vector3d p = world_.palm();
  const Eigen::Vector2d f = world_.finger_offsets();
  canvas.rect({p.x() - 0.01, p.y() - f[1] - 0.005, p.x() + 0.01, p.y() + f[0] + 0.005},
              {0.2, 0.2, 0.2, 0.5}, core::colors::kBlack);
}

}  // namespace itorl::envs
