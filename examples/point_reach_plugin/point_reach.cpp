// point_reach: a whole domain in one file, built outside the itorl tree and loaded with
// --plugin. A point mass in the square [-1, 1]² must reach a goal it never observes: only the
// demonstration shows where the goal is (the critic alone sees it, as ω). The expert is a
// straight-line controller. The domain shows the whole contract of envs/registry.h and
// envs/env.h: suites, presets, a config section, a factory, action bounds other than [-1, 1],
// full-state demo starts through the demos' env_states, and drawing.
//
//   itorl check --plugin libpoint_reach.so
//   itorl train --plugin libpoint_reach.so --set suite.name=point_reach/single --run runs/reach
//
// (its first preset, "small": the run size of 15 minutes; --set suite.preset=tiny: a minute)

#include <algorithm>
#include <array>
#include <cmath>

#include "core/canvas.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/rng.h"
#include "envs/registry.h"

namespace point_reach {
using namespace itorl;

/// The "point_reach" config section.
struct Options {
  double dt = 0.1;                 ///< seconds per step
  double damping = 0.8;            ///< velocity kept per step
  double max_force = 2.0;          ///< actions are forces in [-max_force, max_force]²
  double goal_radius = 0.08;       ///< success within this distance of the goal
  double min_distance = 0.6;       ///< demos' goals at least this far from their start
  double gain = 6.0;               ///< the expert: force = gain · (goal - p) - damping_gain · v,
  double damping_gain = 2.0;       ///< scaled into the bounds (so the path stays a straight line)
  double time_limit_factor = 1.5;  ///< truncation after factor · T_demo + margin steps
  int time_limit_margin = 10;
  int record_time_limit = 200;  ///< time limit without a demo (recording the expert)
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(Options, dt, damping, max_force, goal_radius,
                                                min_distance, gain, damping_gain, time_limit_factor,
                                                time_limit_margin, record_time_limit)

void validate(const Options& o) {
  auto require = [](bool ok, const char* key, const char* what) {
    if (!ok)
      throw core::Error("", std::string("point_reach.") + key, std::string("must be ") + what);
  };
  require(o.dt > 0 && o.dt < 1, "dt", "in (0, 1)");
  require(o.damping >= 0 && o.damping < 1, "damping", "in [0, 1)");
  require(o.max_force > 0 && std::isfinite(o.max_force), "max_force", "positive");
  require(o.goal_radius > 0 && o.goal_radius < 0.5, "goal_radius", "in (0, 0.5)");
  require(o.min_distance >= 0 && o.min_distance < 1.5, "min_distance", "in [0, 1.5)");
  require(o.gain > 0 && o.damping_gain >= 0, "gain", "positive (damping_gain >= 0)");
  require(o.time_limit_factor > 0 && o.time_limit_margin >= 0, "time_limit_factor",
          "positive (time_limit_margin >= 0)");
  require(o.record_time_limit >= 1, "record_time_limit", ">= 1");
}

envs::EnvSpec make_spec(const Options& o, const std::string& name) {
  envs::EnvSpec s;
  s.name = name;
  s.observation_dim = 4;  // x, y, vx, vy: the goal is not observed
  s.action_dim = 2;
  s.feature_dim = 2;
  s.feature_names = {"x", "y"};
  s.task_param_dim = 2;  // the goal (critic only)
  s.action_low = {-o.max_force, -o.max_force};
  s.action_high = {o.max_force, o.max_force};
  return s;
}

/// One simulation: state (x, y, vx, vy). Not thread-safe.
class Env : public envs::Env {
 public:
  Env(Options o, std::string name) : o_(o), spec_(make_spec(o, name)) {}
  const envs::EnvSpec& spec() const override { return spec_; }

  Eigen::VectorXf reset(const envs::Task& task, uint64_t) override {
    const auto& start = task.start.empty() ? task.info.start : task.start;
    if ((start.size() != 2 && start.size() != 4) || task.info.goal.size() != 2)
      throw core::Error("", "task", "point_reach needs a start (x, y[, vx, vy]) and a goal (x, y)");
    for (int i = 0; i < 4; ++i) state_[i] = i < static_cast<int>(start.size()) ? start[i] : 0.0;
    for (int i = 0; i < 2; ++i) state_[i] = std::clamp(state_[i], -1.0, 1.0);
    goal_ = {task.info.goal[0], task.info.goal[1]};
    omega_ = {static_cast<float>(goal_[0]), static_cast<float>(goal_[1])};
    time_limit_ = task.time_limit > 0 ? task.time_limit
                  : task.demo
                      ? static_cast<int>(std::ceil(o_.time_limit_factor * task.demo->length())) +
                            o_.time_limit_margin
                      : o_.record_time_limit;
    steps_ = 0;
    done_ = false;
    return observation();
  }

  envs::StepResult step(const Eigen::Ref<const Eigen::VectorXf>& action) override {
    if (done_)
      throw core::Error("", "step", "the episode has ended (or never began): call reset()");
    if (action.size() != 2 || !action.allFinite())
      throw core::Error("", "action", "expected 2 finite values");
    envs::StepResult r;
    for (int i = 0; i < 2; ++i) {
      const double force = std::clamp<double>(action[i], -o_.max_force, o_.max_force);
      double& p = state_[i];
      double& v = state_[2 + i];
      v = o_.damping * v + o_.dt * force;
      p += o_.dt * v;
      if (std::abs(p) > 1.0) {  // the walls stop the mass
        p = std::clamp(p, -1.0, 1.0);
        v = 0.0;
      }
    }
    ++steps_;
    if (std::hypot(state_[0] - goal_[0], state_[1] - goal_[1]) < o_.goal_radius) {
      r.terminated = true;
      r.info.success = true;
      r.reward = 1.0;
    }
    r.truncated = !r.terminated && steps_ >= time_limit_;
    done_ = r.terminated || r.truncated;
    r.observation = observation();
    return r;
  }

  Eigen::VectorXf features() const override {
    return Eigen::Vector2f(static_cast<float>(state_[0]), static_cast<float>(state_[1]));
  }
  const std::vector<float>& task_param() const override { return omega_; }
  int steps() const override { return steps_; }

  void render(core::Canvas& canvas) const override {
    canvas.circle({state_[0], state_[1]}, 5.0, core::colors::kRed);
  }

  /// The demo's full state at `step` (its env_states), with noise on the position.
  std::vector<double> start_state(const core::Demo& demo, int step, double noise,
                                  core::Rng& rng) const override {
    if (demo.env_states.cols() != 4 || step < 0 || step >= demo.env_states.rows())
      throw core::Error("", "env_states",
                        "a point_reach demo needs (T+1, 4) env states (x, y, vx, vy), got (" +
                            std::to_string(demo.env_states.rows()) + ", " +
                            std::to_string(demo.env_states.cols()) + ") asked for step " +
                            std::to_string(step));
    std::vector<double> s(4);
    for (int i = 0; i < 4; ++i)
      s[i] = demo.env_states(step, i) + (i < 2 && noise > 0 ? noise * rng.normal() : 0);
    return s;
  }

  std::array<double, 4> state() const { return state_; }

 private:
  Eigen::VectorXf observation() const {
    Eigen::VectorXf o(4);
    for (int i = 0; i < 4; ++i) o[i] = static_cast<float>(state_[i]);
    return o;
  }

  Options o_;
  envs::EnvSpec spec_;
  std::array<double, 4> state_{};
  std::array<double, 2> goal_{};
  std::vector<float> omega_;
  int steps_ = 0, time_limit_ = 0;
  bool done_ = true;
};

class Suite : public envs::TaskSuite {
 public:
  Suite(const envs::SuiteOptions& suite, Options o) : suite_(suite), o_(o) {
    validate(o_);
    if (suite.new_maps > 0)
      throw core::Error("", "suite.new_maps", "point_reach has one world: must be 0");
    spec_ = make_spec(o_, suite.name);
  }
  const std::string& name() const override { return suite_.name; }
  const envs::EnvSpec& spec() const override { return spec_; }
  nlohmann::json env_options() const override { return o_; }
  std::unique_ptr<envs::Env> make_env() const override {
    return std::make_unique<Env>(o_, suite_.name);
  }

  core::DemoSet generate(uint64_t seed, core::Progress* progress) const override {
    core::DemoSet set;
    set.spec = envs::demo_set_spec(suite_.name, spec_, o_);
    core::Rng rng(seed);
    Env env(o_, suite_.name);
    const int per_map = suite_.train_demos_per_map + suite_.new_demos_per_map;
    for (int m = 0; m < suite_.maps; ++m)
      for (int i = 0; i < per_map; ++i) {
        core::TaskInfo task;
        task.split = i < suite_.train_demos_per_map ? core::kSplitTrain : core::kSplitNewDemo;
        task.map_id = m;
        do {
          task.start = {rng.uniform(-0.8, 0.8), rng.uniform(-0.8, 0.8)};
          task.goal = {rng.uniform(-0.8, 0.8), rng.uniform(-0.8, 0.8)};
        } while (std::hypot(task.goal[0] - task.start[0], task.goal[1] - task.start[1]) <
                 o_.min_distance);
        task.task_param = {static_cast<float>(task.goal[0]), static_cast<float>(task.goal[1])};
        set.demos.push_back(record(env, task));
        if (progress) progress->advance();
      }
    return set;
  }

  core::Box picture_world() const override { return {-1.1, -1.1, 1.1, 1.25}; }

  void draw(core::Canvas& canvas, const envs::Env& env, const core::Demo& demo,
            const core::MatrixRF& path, const std::string& title) const override {
    canvas.clear();
    canvas.rect({-1, -1, 1, 1}, {0.96, 0.96, 0.96, 1}, core::colors::kBlack);
    for (Eigen::Index t = 0; t < demo.features.rows(); ++t)
      canvas.circle({demo.features(t, 0), demo.features(t, 1)}, 2.5, core::colors::kGray);
    std::vector<core::Point> points;
    for (Eigen::Index t = 0; t < path.rows(); ++t) points.push_back({path(t, 0), path(t, 1)});
    if (points.size() > 1) canvas.polyline(points, core::colors::kRed, 2.0);
    canvas.circle({demo.task.start[0], demo.task.start[1]}, 5.0, core::colors::kBlue);
    canvas.circle({demo.task.goal[0], demo.task.goal[1]}, 5.0, core::colors::kGreen);
    env.render(canvas);
    canvas.text({-1.05, 1.08}, title, std::max(10.0, canvas.width() / 50.0));
  }

 private:
  // The expert: a PD force scaled into the bounds, so the mass moves straight to the goal.
  core::Demo record(Env& env, const core::TaskInfo& task) const {
    envs::Task t;
    t.info = task;
    core::Demo d;
    d.task = task;
    std::vector<Eigen::VectorXf> obs{env.reset(t, 0)}, feats{env.features()}, acts;
    std::vector<std::array<double, 4>> states{env.state()};
    bool success = false;
    for (int k = 0; k < o_.record_time_limit && !success; ++k) {
      const auto s = env.state();
      Eigen::Vector2d f(o_.gain * (task.goal[0] - s[0]) - o_.damping_gain * s[2],
                        o_.gain * (task.goal[1] - s[1]) - o_.damping_gain * s[3]);
      const double largest = f.cwiseAbs().maxCoeff();
      if (largest > o_.max_force) f *= o_.max_force / largest;
      const Eigen::VectorXf a = f.cast<float>();
      const envs::StepResult r = env.step(a);
      acts.push_back(a);
      obs.push_back(r.observation);
      feats.push_back(env.features());
      states.push_back(env.state());
      d.rewards.push_back(r.reward);
      d.terminations.push_back(r.terminated ? 1 : 0);
      d.truncations.push_back(r.truncated ? 1 : 0);
      success = r.info.success;
      if (r.terminated || r.truncated) break;
    }
    if (!success) throw core::Error("", "expert", "the point_reach expert missed its goal (a bug)");
    const auto T = static_cast<Eigen::Index>(acts.size());
    d.observations.resize(T + 1, 4);
    d.features.resize(T + 1, 2);
    d.actions.resize(T, 2);
    d.env_states.resize(T + 1, 4);
    for (Eigen::Index k = 0; k <= T; ++k) {
      d.observations.row(k) = obs[static_cast<size_t>(k)].transpose();
      d.features.row(k) = feats[static_cast<size_t>(k)].transpose();
      for (int i = 0; i < 4; ++i) d.env_states(k, i) = states[static_cast<size_t>(k)][i];
      if (k < T) d.actions.row(k) = acts[static_cast<size_t>(k)].transpose();
    }
    return d;
  }

  envs::SuiteOptions suite_;
  Options o_;
  envs::EnvSpec spec_;
};

envs::Domain domain() {
  envs::Domain d;
  d.name = "point_reach";
  d.description = "a 2-D point mass reaching a goal only the demo shows (example plugin)";
  envs::SuiteEntry single;
  single.name = "point_reach/single";
  single.label = "single";
  single.description = "one world, random starts and goals";
  d.suites = {single};
  d.presets = {"small", "tiny"};
  d.defaults = Options{};
  d.preset = [](const std::string&, const std::string& preset) {
    const bool tiny = preset == "tiny";
    return nlohmann::json{{"suite",
                           {{"maps", 1},
                            {"train_demos_per_map", tiny ? 6 : 40},
                            {"new_demos_per_map", tiny ? 2 : 20},
                            {"new_maps", 0},
                            {"new_map_demos", 0}}}};
  };
  d.make = [](const envs::SuiteOptions& suite, const nlohmann::json& section) {
    return std::make_unique<Suite>(suite, section.get<Options>());
  };
  return d;
}

ITORL_REGISTER_DOMAIN(domain);

}  // namespace point_reach
