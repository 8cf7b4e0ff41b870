#include "envs/manip/manip_expert.h"

#include <algorithm>
#include <cmath>

namespace itorl::envs {
namespace {

constexpr double kReached = 1e-4;   // metres: a waypoint is reached this close
constexpr double kRelease = 0.002;  // a placed object is let go this far above its rest
constexpr int kCloseSteps = 6, kOpenSteps = 4;

/// Picks the object at `at` (on the table or a stack), coming in at `approach` height, and lifts
/// it to `carry` height.
void pick(std::vector<ManipWaypoint>& plan, const Eigen::Vector3d& at, double approach,
          double carry) {
  const double grasp_z = at.z() + ManipWorld::kGraspHeight;
  plan.push_back({{at.x(), at.y(), approach}, true, 0});
  plan.push_back({{at.x(), at.y(), grasp_z}, true, 0});
  plan.push_back({{at.x(), at.y(), grasp_z}, false, kCloseSteps});
  plan.push_back({{at.x(), at.y(), carry}, false, 0});
}
void pick(std::vector<ManipWaypoint>& plan, const Eigen::Vector3d& at, double carry) {
  pick(plan, at, carry, carry);
}

/// Carries the held object over `to` (its centre's resting place), lowers, opens and rises.
void place(std::vector<ManipWaypoint>& plan, const Eigen::Vector3d& to, double carry) {
  const double release_z = to.z() + ManipWorld::kGraspHeight + kRelease;
  plan.push_back({{to.x(), to.y(), carry}, false, 0});
  plan.push_back({{to.x(), to.y(), release_z}, false, 0});
  plan.push_back({{to.x(), to.y(), release_z}, true, kOpenSteps});
  plan.push_back({{to.x(), to.y(), carry}, true, 0});
}

}  // namespace

bool manip_fingers_clear(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double size) {
  // The open fingers span ±(kFingerOpen + 5 mm) along y and ±1 cm along x around the palm; a
  // cube reaches size / 2 beyond its centre; 1 cm to spare.
  const Eigen::Vector2d d = (a - b).cwiseAbs();
  return d.x() >= 0.01 + size / 2 + 0.01 ||
         d.y() >= ManipWorld::kFingerOpen + 0.005 + size / 2 + 0.01;
}

bool manip_carry_clear(const Eigen::Vector2d& from, const Eigen::Vector2d& to,
                       const Eigen::Vector2d& object, double size) {
  // Carried low, the held cube (size / 2 around the palm) and the fingers closed on it (±1 cm
  // along x, out to size / 2 + 1 cm along y) lead; a cube reaches size / √2 from its centre
  // whatever its yaw; 1 cm to spare. Swept in 5 mm steps.
  const double reach = size / std::sqrt(2.0) + 0.01;
  const double rx = std::max(ManipWorld::kPalmHalfX, size / 2) + reach,
               ry = size / 2 + 0.01 + reach;
  const int n = 1 + static_cast<int>(std::ceil((to - from).norm() / 0.005));
  for (int k = 0; k <= n; ++k) {
    const Eigen::Vector2d d =
        (object - (from + (to - from) * (static_cast<double>(k) / n))).cwiseAbs();
    if (d.x() < rx && d.y() < ry) return false;
  }
  return true;
}

std::vector<ManipWaypoint> manip_expert_plan(const ManipEnv& env) {
  const ManipWorld& w = env.world();
  const ManipGoal& g = env.goal();
  const double s = env.options().object_size;
  std::vector<ManipWaypoint> plan;
  switch (g.kind) {
    case ManipKind::kGrasp: {
      const double hover = env.options().hover;
      const Eigen::Vector3d at = w.object(g.object);
      const Eigen::Vector3d t = g.target + Eigen::Vector3d(0, 0, ManipWorld::kGraspHeight);
      if (!env.blocked()) {
        pick(plan, at, hover);
        plan.push_back({{t.x(), t.y(), hover}, false, 0});
        plan.push_back({t, false, 2});
        break;
      }
      // grasp_blocked: carried low where the way is clear, over the clutter where it is not, in
      // a straight line (act() moves each axis at most one unit, so a far waypoint would be
      // reached at 45° first): waypoints at most one step apart on every axis.
      bool clear = true;
      for (int i = 0; i < w.objects(); ++i)
        if (i != g.object &&
            !manip_carry_clear(at.head<2>(), t.head<2>(), w.object(i).head<2>(), s))
          clear = false;
      const double carry = clear ? env.options().blocked_carry : hover;
      pick(plan, at, hover, carry);
      const Eigen::Vector3d from(at.x(), at.y(), carry), to(t.x(), t.y(), carry);
      const int n =
          static_cast<int>(std::ceil((to - from).lpNorm<Eigen::Infinity>() / env.options().step));
      for (int k = 1; k < n; ++k)
        plan.push_back({from + (to - from) * (static_cast<double>(k) / n), false, 0});
      plan.push_back({to, false, 0});
      plan.push_back({t, false, 2});
      break;
    }
    case ManipKind::kStack: {
      // Above a stack of two with a block in hand: carried clear of the second block's top.
      const double carry = env.options().hover + 2 * s;
      const Eigen::Vector3d base = w.object(0);
      for (int i = 1; i < 3; ++i) {
        pick(plan, w.object(i), carry);
        place(plan, base + Eigen::Vector3d(0, 0, i * s), carry);
      }
      break;
    }
    case ManipKind::kCollect: {
      const double carry = env.options().hover;
      const int n = w.objects();
      for (int i = 0; i < n; ++i) {
        // Slots in a row along x through the square's centre, 5 cm apart.
        const double x = (i - (n - 1) / 2.0) *
                         std::min(0.05, 2 * (env.options().area_half - s / 2) / std::max(1, n - 1));
        pick(plan, w.object(i), carry);
        place(plan, {g.target.x() + x, g.target.y(), s / 2}, carry);
      }
      break;
    }
  }
  for (ManipWaypoint& p : plan) p.palm = w.clamp_palm(p.palm);
  return plan;
}

Eigen::Vector4f ManipExpert::act(const ManipEnv& env) {
  const double step = env.options().step;
  while (next_ < plan_.size()) {
    const ManipWaypoint& p = plan_[next_];
    const Eigen::Vector3d d = p.palm - env.world().palm();
    if (d.lpNorm<Eigen::Infinity>() > kReached) {
      const Eigen::Vector3d a = (d / step).cwiseMax(-1.0).cwiseMin(1.0);
      return {static_cast<float>(a.x()), static_cast<float>(a.y()), static_cast<float>(a.z()),
              p.open ? 1.0f : -1.0f};
    }
    if (held_ < p.hold) {
      ++held_;
      return {0, 0, 0, p.open ? 1.0f : -1.0f};
    }
    ++next_;
    held_ = 0;
  }
  return {0, 0, 0, plan_.empty() || plan_.back().open ? 1.0f : -1.0f};
}

}  // namespace itorl::envs
