#pragma once
// envs::MazeEnv: the demo-navigation maze (paper Sec. 5.1, App. D.1), collisions through Box2D.
//
// A point agent moves by its clipped action a ∈ [-1, 1]². A move whose segment crosses a wall or
// an obstacle ends the episode (terminated, dead, reward -c, the agent stays where it was);
// ending within goal_radius of the goal ends it too (terminated, success, +c); otherwise the
// reward is 0 and the time limit truncates the episode. Observation: 8 ray readings (up, down,
// left, right, up-left, up-right, down-left, down-right; offsets (±1, ±1)·l so diagonals are
// l·√2 long), each the distance to the first wall or obstacle or the ray's length, then (x, y)
// when coordinates are on. Features (reward space): the true (x, y), also without coordinates.

#include <memory>
#include <optional>
#include <vector>

#include "envs/env.h"
#include "envs/maze/maze_layout.h"
#include "envs/maze/maze_obstacles.h"
#include "envs/maze/maze_options.h"

class b2World;
class b2Body;

namespace itorl::envs {

/// The 8 ray directions, in observation order (unit offsets; multiply by view_length).
const std::array<Eigen::Vector2d, 8>& maze_ray_offsets();

/// How near a wall (a segment without thickness) an offset start counts as on it, and is
/// drawn again: the reference's start noise, a tenth of the longest move.
inline constexpr double kStartWallMargin = 0.1;

/// One maze simulation. Owns its Box2D world; shares layouts. Not thread-safe.
class MazeEnv : public Env {
 public:
  explicit MazeEnv(MazeOptions options, std::string name = "maze");
  ~MazeEnv() override;
  MazeEnv(const MazeEnv&) = delete;
  MazeEnv& operator=(const MazeEnv&) = delete;

  const EnvSpec& spec() const override { return spec_; }
  /// Starts `task`: the layout is generated from task.info.map_seed (kept while it does not
  /// change), obstacles are drawn from `seed` along task.demo when obstacles are on.
  Eigen::VectorXf reset(const Task& task, uint64_t seed) override;
  StepResult step(const Eigen::Ref<const Eigen::VectorXf>& action) override;
  Eigen::VectorXf features() const override;
  const std::vector<float>& task_param() const override { return task_param_; }
  int steps() const override { return steps_; }
  void render(core::Canvas& canvas) const override;
  /// The demo's position at `step`, plus N(0, noise²) on x and y.
  std::vector<double> start_state(const core::Demo& demo, int step, double noise,
                                  core::Rng& rng) const override;
  /// The demo's first position plus U(-range, range) on x and y (x drawn first); nullopt when
  /// that lies outside the world or within kStartWallMargin of a wall of the demo's map.
  std::optional<std::vector<double>> offset_start(const core::Demo& demo, double range,
                                                  core::Rng& rng) const override;
  /// "N obstacles".
  std::string summary() const override;

  /// Uses `layout` for the following resets whose map seed matches it (skips generation).
  void set_layout(std::shared_ptr<const MazeLayout> layout);
  /// Places these obstacles instead of drawn ones for the current episode (tests, tools).
  void set_obstacles(std::vector<Obstacle> obstacles);

  const MazeOptions& options() const { return options_; }
  const MazeLayout& layout() const { return *layout_; }
  const std::vector<Obstacle>& obstacles() const { return obstacles_; }
  const Eigen::Vector2d& position() const { return position_; }
  const Eigen::Vector2d& goal() const { return goal_; }
  int time_limit() const { return time_limit_; }
  /// The 8 ray readings at `p` against walls and obstacles.
  std::array<double, 8> rays(const Eigen::Vector2d& p) const;
  /// The fraction in [0, 1] of the segment a→b before its first wall or obstacle, or nullopt.
  std::optional<double> first_hit(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const;
  /// The observation at the current position.
  Eigen::VectorXf observation() const;

 private:
  void build_walls();
  void flush_broadphase();

  MazeOptions options_;
  EnvSpec spec_;
  std::shared_ptr<const MazeLayout> layout_;
  std::unique_ptr<b2World> world_;
  b2Body* walls_ = nullptr;
  b2Body* obstacle_body_ = nullptr;
  std::vector<Obstacle> obstacles_;
  std::vector<float> task_param_;
  Eigen::Vector2d position_{0, 0}, goal_{0, 0};
  int steps_ = 0;
  int time_limit_ = 0;
  bool done_ = true;
};

/// ω of a maze task: goal / half_extent (2), then the layout's passage bits (2·cells²), so the
/// critic sees both the goal and the map, also on maps it has never seen.
std::vector<float> maze_task_param(const MazeLayout& layout, const Eigen::Vector2d& goal);

/// The maze EnvSpec for these options.
EnvSpec maze_spec(const MazeOptions& options, const std::string& name);

}  // namespace itorl::envs
