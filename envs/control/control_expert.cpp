#include "envs/control/control_expert.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/rng.h"

namespace itorl::envs {
namespace {
constexpr double kL1 = ControlEnv::kReacherLink0, kL2 = ControlEnv::kReacherLink1;
double wrap(double a) { return std::remainder(a, 2 * M_PI); }
}  // namespace

Eigen::Vector2d reacher_inverse_kinematics(const Eigen::Vector2d& target, double current_q1) {
  const double r2 = target.squaredNorm();
  const double c = std::clamp((r2 - kL1 * kL1 - kL2 * kL2) / (2 * kL1 * kL2), -1.0, 1.0);
  const double q1 = (current_q1 >= 0 ? 1.0 : -1.0) * std::acos(c);
  const double q0 =
      std::atan2(target.y(), target.x()) - std::atan2(kL2 * std::sin(q1), kL1 + kL2 * std::cos(q1));
  return {q0, q1};
}

Eigen::VectorXf ReacherExpert::act(const ControlEnv& env) {
  if (env.kind() != ControlKind::kReacher)
    throw core::Error("", "expert", "the Reacher expert acts on control/reacher only");
  const Eigen::VectorXd q = env.sim().qpos(), v = env.sim().qvel();
  const Eigen::Vector2d want = reacher_inverse_kinematics(env.goal(), q[1]);
  // Joint 1 is limited to ±3.0 rad: a target that needs more is the arm folded on itself.
  const double e0 = wrap(want[0] - q[0]), e1 = std::clamp(want[1], -3.0, 3.0) - q[1];
  Eigen::VectorXf u(2);
  u[0] = static_cast<float>(std::clamp(kKp * e0 - kKd * v[0], -1.0, 1.0));
  u[1] = static_cast<float>(std::clamp(kKp * e1 - kKd * v[1], -1.0, 1.0));
  return u;
}

Eigen::VectorXf RandomActions::act(const ControlEnv& env) {
  core::Rng rng(state_++);
  const EnvSpec& spec = env.spec();
  Eigen::VectorXf a(spec.action_dim);
  for (int i = 0; i < spec.action_dim; ++i)
    a[i] = static_cast<float>(rng.uniform(spec.action_low[static_cast<size_t>(i)],
                                          spec.action_high[static_cast<size_t>(i)]));
  return a;
}

}  // namespace itorl::envs
