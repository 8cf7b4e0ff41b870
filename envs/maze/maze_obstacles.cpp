#include "envs/maze/maze_obstacles.h"

#include <algorithm>
#include <cmath>

namespace itorl::envs {
namespace {

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                        const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

}  // namespace

bool Obstacle::contains(const Eigen::Vector2d& p) const {
  for (int i = 0; i < 4; ++i)
    if (cross(corners[(i + 1) % 4] - corners[i], p - corners[i]) < 0) return false;
  return true;
}

double Obstacle::distance(const Eigen::Vector2d& p) const {
  if (contains(p)) return 0.0;
  double d = INFINITY;
  for (int i = 0; i < 4; ++i)
    d = std::min(d, segment_distance(p, corners[i], corners[(i + 1) % 4]));
  return d;
}

Eigen::Index nearest_demo_step(const core::MatrixRF& path, const Eigen::Vector2d& start) {
  Eigen::Index best = 0;
  double best_d = INFINITY;
  for (Eigen::Index k = 0; k < path.rows(); ++k) {
    const double d = (Eigen::Vector2d(path(k, 0), path(k, 1)) - start).squaredNorm();
    if (d < best_d) best_d = d, best = k;
  }
  return best;
}

std::vector<Obstacle> place_obstacles(const core::MatrixRF& path, const core::MatrixRF& actions,
                                      const Eigen::Vector2d& start, const Eigen::Vector2d& goal,
                                      double goal_radius, const ObstacleOptions& o,
                                      core::Rng& rng) {
  std::vector<Obstacle> out;
  const Eigen::Index T = actions.rows();
  if (T < 3 || path.rows() != T + 1) return out;
  auto position = [&](Eigen::Index k) { return Eigen::Vector2d(path(k, 0), path(k, 1)); };
  auto action = [&](Eigen::Index k) { return Eigen::Vector2d(actions(k, 0), actions(k, 1)); };
  const bool forward = o.extent == "forward";

  const Eigen::Index first = nearest_demo_step(path, start) + 1;
  for (Eigen::Index k = first; k + 1 < T && static_cast<int>(out.size()) < o.max_count; ++k) {
    if ((position(k) - start).cwiseAbs().maxCoeff() < o.start_clearance) continue;
    if (!(action(k - 1) == action(k) && action(k) == action(k + 1))) continue;
    const Eigen::Vector2d step = position(k + 1) - position(k);
    if (step.norm() < 1e-9 || !rng.bernoulli(o.probability)) continue;

    const Eigen::Vector2d d = step.normalized();
    const Eigen::Vector2d n(-d.y(), d.x());
    const Eigen::Vector2d p = position(k) + rng.uniform(0.4, 0.6) * step;
    const double side = rng.bernoulli(0.5) ? 1.0 : -1.0;
    const double near_offset = side * o.near_side;
    const double far_offset = (rng.bernoulli(o.block_probability) ? -side : side) * o.far_side;
    const double length = rng.uniform(o.length_min, o.length_max);
    const double back = forward ? 0.0 : -length / 2, front = forward ? length : length / 2;
    const double lo = std::min(near_offset, far_offset), hi = std::max(near_offset, far_offset);
    Obstacle obstacle{{p + back * d + lo * n, p + front * d + lo * n, p + front * d + hi * n,
                       p + back * d + hi * n},
                      static_cast<int>(k)};
    if (obstacle.distance(start) < 0.1 || obstacle.distance(goal) < goal_radius) continue;
    out.push_back(obstacle);
    k += o.skip_after;
  }
  return out;
}

}  // namespace itorl::envs
