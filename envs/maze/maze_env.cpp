#include "envs/maze/maze_env.h"

#include <box2d/box2d.h>

#include <cmath>

#include "core/canvas.h"
#include "core/error.h"
#include "core/rng.h"

namespace itorl::envs {
namespace {

b2Vec2 to_b2(const Eigen::Vector2d& p) {
  return {static_cast<float>(p.x()), static_cast<float>(p.y())};
}

// Keeps the closest hit: returning the fraction clips the ray to it.
class ClosestHit : public b2RayCastCallback {
 public:
  float ReportFixture(b2Fixture*, const b2Vec2&, const b2Vec2&, float fraction) override {
    hit = true;
    closest = fraction;
    return fraction;
  }
  bool hit = false;
  float closest = 1.0f;
};

}  // namespace

const std::array<Eigen::Vector2d, 8>& maze_ray_offsets() {
  static const std::array<Eigen::Vector2d, 8> offsets{
      Eigen::Vector2d(0, 1),   Eigen::Vector2d(0, -1), Eigen::Vector2d(-1, 0),
      Eigen::Vector2d(1, 0),   Eigen::Vector2d(-1, 1), Eigen::Vector2d(1, 1),
      Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, -1)};
  return offsets;
}

EnvSpec maze_spec(const MazeOptions& options, const std::string& name) {
  EnvSpec s;
  s.name = name;
  s.observation_dim = options.coordinates ? 10 : 8;
  s.action_dim = 2;
  s.action_low = {-1.0, -1.0};
  s.action_high = {1.0, 1.0};
  s.feature_dim = 2;
  s.feature_names = {"x", "y"};
  s.failure = "dead";  // hit a wall or an obstacle
  s.task_param_dim = 2 + 2 * options.cells * options.cells;
  return s;
}

std::vector<float> maze_task_param(const MazeLayout& layout, const Eigen::Vector2d& goal) {
  std::vector<float> w{static_cast<float>(goal.x() / layout.half_extent()),
                       static_cast<float>(goal.y() / layout.half_extent())};
  const auto bits = layout.passage_bits();
  w.insert(w.end(), bits.begin(), bits.end());
  return w;
}

MazeEnv::MazeEnv(MazeOptions options, std::string name)
    : options_(options),
      spec_(maze_spec(options, name)),
      world_(std::make_unique<b2World>(b2Vec2(0, 0))) {
  validate(options_);
}

MazeEnv::~MazeEnv() = default;

void MazeEnv::set_layout(std::shared_ptr<const MazeLayout> layout) {
  if (layout_ == layout) return;
  layout_ = std::move(layout);
  build_walls();
}

void MazeEnv::build_walls() {
  if (walls_) world_->DestroyBody(walls_);
  b2BodyDef def;  // static by default
  walls_ = world_->CreateBody(&def);
  for (const Segment& s : layout_->walls()) {
    b2EdgeShape edge;
    edge.SetTwoSided(to_b2(s.a), to_b2(s.b));
    walls_->CreateFixture(&edge, 0.0f);
  }
  flush_broadphase();
}

void MazeEnv::flush_broadphase() {
  // Box2D keeps every new proxy in a move buffer until the next b2World::Step, and scans that
  // buffer linearly on each DestroyProxy. This world never steps (collisions are ray casts), so
  // without this the buffer grows by every fixture of every episode: O(episodes) per reset and
  // unbounded memory. A zero-length step only finds new contacts (none: all bodies are static).
  world_->Step(0.0f, 0, 0);
}

void MazeEnv::set_obstacles(std::vector<Obstacle> obstacles) {
  for (const Obstacle& o : obstacles) {
    // Box2D asserts (or silently substitutes a box) on a polygon of no area.
    double area2 = 0;
    for (size_t i = 0; i < 4; ++i) {
      const auto &a = o.corners[i], &b = o.corners[(i + 1) % 4];
      area2 += a.x() * b.y() - a.y() * b.x();
    }
    if (!(area2 > 1e-5))
      throw core::Error("", "obstacle",
                        "an obstacle must be a counter-clockwise rectangle of positive area");
  }
  if (obstacle_body_) world_->DestroyBody(obstacle_body_);
  obstacle_body_ = nullptr;
  obstacles_ = std::move(obstacles);
  if (obstacles_.empty()) return;
  b2BodyDef def;
  obstacle_body_ = world_->CreateBody(&def);
  for (const Obstacle& o : obstacles_) {
    b2Vec2 corners[4];
    for (int i = 0; i < 4; ++i) corners[i] = to_b2(o.corners[static_cast<size_t>(i)]);
    b2PolygonShape shape;
    shape.Set(corners, 4);
    obstacle_body_->CreateFixture(&shape, 0.0f);
  }
  flush_broadphase();
}

Eigen::VectorXf MazeEnv::reset(const Task& task, uint64_t seed) {
  const core::TaskInfo& info = task.info;
  const std::vector<double>& start = task.start.empty() ? info.start : task.start;
  if (start.size() != 2 || info.goal.size() != 2)
    throw core::Error("", "task", "a maze task needs a 2-d start and goal");
  if (!layout_ || layout_->seed() != info.map_seed || layout_->cells() != options_.cells)
    set_layout(std::make_shared<const MazeLayout>(
        MazeLayout::generate(info.map_seed, options_.cells, options_.cell_size)));
  position_ = {start[0], start[1]};
  goal_ = {info.goal[0], info.goal[1]};
  task_param_ = info.task_param.empty() ? maze_task_param(*layout_, goal_) : info.task_param;
  steps_ = 0;
  done_ = false;
  time_limit_ = episode_time_limit(task, options_.time_limit_factor, options_.time_limit_margin,
                                   options_.record_time_limit);

  std::vector<Obstacle> obstacles;
  if (options_.obstacles && task.demo) {
    if (task.demo->features.cols() < 2 || task.demo->actions.cols() != 2)
      throw core::Error("", "task.demo",
                        "maze obstacles need a demo with (x, y) features and 2-d actions");
    core::Rng rng(seed);
    obstacles = place_obstacles(task.demo->features, task.demo->actions, position_, goal_,
                                options_.goal_radius, options_.obstacle, rng);
  }
  set_obstacles(std::move(obstacles));
  return observation();
}

std::optional<double> MazeEnv::first_hit(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
  const b2Vec2 from = to_b2(a), to = to_b2(b);
  // Box2D asserts on a zero-length ray, in its own float precision: a move too short to show
  // in float cannot cross anything.
  if ((to - from).LengthSquared() <= 0.0f) return std::nullopt;
  ClosestHit callback;
  world_->RayCast(&callback, from, to);
  if (!callback.hit) return std::nullopt;
  return static_cast<double>(callback.closest);
}

std::array<double, 8> MazeEnv::rays(const Eigen::Vector2d& p) const {
  std::array<double, 8> out{};
  const auto& offsets = maze_ray_offsets();
  for (size_t i = 0; i < 8; ++i) {
    const Eigen::Vector2d ray = offsets[i] * options_.view_length;
    const auto hit = first_hit(p, p + ray);
    out[i] = (hit ? *hit : 1.0) * ray.norm();
  }
  return out;
}

Eigen::VectorXf MazeEnv::observation() const {
  Eigen::VectorXf obs(spec_.observation_dim);
  const auto r = rays(position_);
  for (int i = 0; i < 8; ++i) obs[i] = static_cast<float>(r[static_cast<size_t>(i)]);
  if (options_.coordinates) {
    obs[8] = static_cast<float>(position_.x());
    obs[9] = static_cast<float>(position_.y());
  }
  return obs;
}

Eigen::VectorXf MazeEnv::features() const { return position_.cast<float>(); }

StepResult MazeEnv::step(const Eigen::Ref<const Eigen::VectorXf>& action) {
  if (done_) throw core::Error("", "step", "the episode has ended (or never began): call reset()");
  if (action.size() != 2)
    throw core::Error("", "action", "expected 2 values, got " + std::to_string(action.size()));
  if (!std::isfinite(action[0]) || !std::isfinite(action[1]))
    throw core::Error("", "action", "non-finite value");
  const Eigen::Vector2d a(std::clamp<double>(action[0], spec_.action_low[0], spec_.action_high[0]),
                          std::clamp<double>(action[1], spec_.action_low[1], spec_.action_high[1]));
  StepResult r;
  ++steps_;
  const Eigen::Vector2d next = position_ + a;
  if (first_hit(position_, next)) {
    r.terminated = true;
    r.info.failed = true;
    r.reward = -options_.reward;
  } else {
    position_ = next;
    if ((position_ - goal_).norm() < options_.goal_radius) {
      r.terminated = true;
      r.info.success = true;
      r.reward = options_.reward;
    }
  }
  r.truncated = !r.terminated && steps_ >= time_limit_;
  done_ = r.terminated || r.truncated;
  r.observation = observation();
  return r;
}

std::vector<double> MazeEnv::start_state(const core::Demo& demo, int step, double noise,
                                         core::Rng& rng) const {
  // The demo's position at `step` with Gaussian noise on each coordinate (paper App. C.2).
  if (step < 0 || step > demo.length() || demo.features.cols() < 2)
    throw core::Error("", "start_state",
                      "step " + std::to_string(step) + " is not a state of a demo of " +
                          std::to_string(demo.length()) + " steps with (x, y) features");
  std::vector<double> start;
  for (Eigen::Index k = 0; k < 2; ++k)
    start.push_back(demo.features(step, k) + (noise > 0 ? noise * rng.normal() : 0.0));
  return start;
}

std::optional<std::vector<double>> MazeEnv::offset_start(const core::Demo& demo, double range,
                                                         core::Rng& rng) const {
  if (demo.features.rows() < 1 || demo.features.cols() < 2)
    throw core::Error("", "start_offset", "a maze demo needs (x, y) features");
  if (!(range >= 0 && std::isfinite(range)))
    throw core::Error("", "start_offset",
                      "must be a finite range >= 0, got " + std::to_string(range));
  const double dx = rng.uniform(-range, range);
  const double dy = rng.uniform(-range, range);
  const Eigen::Vector2d p(demo.features(0, 0) + dx, demo.features(0, 1) + dy);
  // The demo's own map: the layout of the last reset if it is that one, else generated.
  std::shared_ptr<const MazeLayout> layout = layout_;
  if (!layout || layout->seed() != demo.task.map_seed || layout->cells() != options_.cells)
    layout = std::make_shared<const MazeLayout>(
        MazeLayout::generate(demo.task.map_seed, options_.cells, options_.cell_size));
  if (!layout->clear_of_walls(p, kStartWallMargin)) return std::nullopt;
  return std::vector<double>{p.x(), p.y()};
}

std::string MazeEnv::summary() const { return std::to_string(obstacles_.size()) + " obstacles"; }

void MazeEnv::render(core::Canvas& canvas) const {
  if (!layout_) return;
  auto pt = [](const Eigen::Vector2d& p) { return core::Point{p.x(), p.y()}; };
  for (const Obstacle& o : obstacles_)
    canvas.polygon({pt(o.corners[0]), pt(o.corners[1]), pt(o.corners[2]), pt(o.corners[3])},
                   core::colors::kBrown);
  for (const Segment& s : layout_->walls())
    canvas.line(pt(s.a), pt(s.b), core::colors::kBlack, 2.0);
  const auto r = rays(position_);
  const auto& offsets = maze_ray_offsets();
  for (size_t i = 0; i < 8; ++i)
    canvas.line(pt(position_), pt(position_ + offsets[i].normalized() * r[i]),
                {0.85, 0.1, 0.1, 0.6}, 1.0, true);
  canvas.circle(pt(position_), 4.0, core::colors::kRed);
}

}  // namespace itorl::envs
