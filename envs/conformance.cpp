#include "envs/conformance.h"

#include <cmath>
#include <exception>
#include <filesystem>
#include <functional>
#include <sstream>

#include "core/canvas.h"
#include "core/error.h"
#include "core/rng.h"

namespace itorl::envs {
namespace {

// An episode as observed: every observation (the reset's first) and whether it ended.
struct Trace {
  std::vector<Eigen::VectorXf> observations;
  std::vector<Eigen::VectorXf> actions;
  bool ended = false;
};

// Random actions inside the bounds until the episode ends or `max_steps` pass.
Trace run_random(Env& env, const Task& task, uint64_t seed, core::Rng& rng, int max_steps) {
  const EnvSpec& spec = env.spec();
  Trace t;
  t.observations.push_back(env.reset(task, seed));
  for (int k = 0; k < max_steps; ++k) {
    Eigen::VectorXf a(spec.action_dim);
    for (int i = 0; i < spec.action_dim; ++i)
      a[i] = static_cast<float>(rng.uniform(spec.action_low[static_cast<size_t>(i)],
                                            spec.action_high[static_cast<size_t>(i)]));
    const StepResult r = env.step(a);
    t.actions.push_back(a);
    t.observations.push_back(r.observation);
    if (r.terminated || r.truncated) {
      t.ended = true;
      break;
    }
  }
  return t;
}

Trace replay(Env& env, const Task& task, uint64_t seed,
             const std::vector<Eigen::VectorXf>& actions) {
  Trace t;
  t.observations.push_back(env.reset(task, seed));
  for (const auto& a : actions) {
    const StepResult r = env.step(a);
    t.observations.push_back(r.observation);
    if (r.terminated || r.truncated) {
      t.ended = true;
      break;
    }
  }
  return t;
}

// "" when equal bit for bit, else where they first differ.
std::string first_difference(const Trace& a, const Trace& b) {
  if (a.observations.size() != b.observations.size())
    return "the episodes last " + std::to_string(a.observations.size() - 1) + " and " +
           std::to_string(b.observations.size() - 1) + " steps";
  for (size_t k = 0; k < a.observations.size(); ++k) {
    const auto &x = a.observations[k], &y = b.observations[k];
    if (x.size() != y.size()) return "step " + std::to_string(k) + ": observation sizes differ";
    for (Eigen::Index i = 0; i < x.size(); ++i)
      if (!(x[i] == y[i]) && !(std::isnan(x[i]) && std::isnan(y[i]))) {
        std::ostringstream m;
        m.precision(9);
        m << "step " << k << ": observation[" << i << "] is " << x[i] << " then " << y[i];
        return m.str();
      }
  }
  return "";
}

Task demo_task(const core::Demo& demo) {
  Task t;
  t.info = demo.task;
  t.demo = &demo;
  return t;
}

}  // namespace

ConformanceReport check_conformance(const TaskSuite& suite, const core::DemoSet& demos,
                                    uint64_t seed, const std::string& picture) {
  ConformanceReport report;
  auto check = [&](const char* name, const std::function<std::string()>& body) {
    ++report.checks;
    std::string failure;
    try {
      failure = body();
    } catch (const std::exception& e) {
      failure = std::string("threw: ") + e.what();
    }
    if (!failure.empty()) report.failures.push_back({name, failure});
  };
  if (demos.demos.empty()) {
    report.failures.push_back({"demos", "the suite generated no demo"});
    return report;
  }
  const EnvSpec& spec = suite.spec();
  const core::Demo& demo = demos.demos.front();
  const core::Demo& other = demos.demos.back();
  const int max_steps = 400;
  core::Rng rng = core::Rng(seed).split(1);

  check("spec", [&]() -> std::string {
    if (spec.observation_dim < 1 || spec.action_dim < 1 || spec.feature_dim < 1)
      return "observation, action and feature dimensions must be >= 1";
    if (static_cast<int>(spec.action_low.size()) != spec.action_dim ||
        static_cast<int>(spec.action_high.size()) != spec.action_dim)
      return "action_low and action_high need action_dim = " + std::to_string(spec.action_dim) +
             " values each";
    for (int i = 0; i < spec.action_dim; ++i) {
      const double lo = spec.action_low[static_cast<size_t>(i)];
      const double hi = spec.action_high[static_cast<size_t>(i)];
      if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
        return "action bounds of dimension " + std::to_string(i) +
               " must be finite with low < high";
    }
    if (static_cast<int>(spec.feature_names.size()) != spec.feature_dim)
      return "feature_names has " + std::to_string(spec.feature_names.size()) +
             " names for feature_dim " + std::to_string(spec.feature_dim);
    const auto& d = demos.spec;
    if (d.observation_dim != spec.observation_dim || d.action_dim != spec.action_dim ||
        d.feature_dim != spec.feature_dim || d.task_param_dim != spec.task_param_dim)
      return "the generated demo set's dimensions differ from the suite's spec";
    demos.validate("generated demos");
    return "";
  });

  check("dimensions and finiteness", [&]() -> std::string {
    auto env = suite.make_env();
    if (env->spec().observation_dim != spec.observation_dim)
      return "the env's spec differs from the suite's";
    core::Rng r = rng.split(2);
    const Trace t = run_random(*env, demo_task(demo), 7, r, max_steps);
    for (size_t k = 0; k < t.observations.size(); ++k) {
      const auto& o = t.observations[k];
      if (o.size() != spec.observation_dim)
        return "step " + std::to_string(k) + ": observation has " + std::to_string(o.size()) +
               " values, spec says " + std::to_string(spec.observation_dim);
      if (!o.allFinite()) return "step " + std::to_string(k) + ": observation not finite";
    }
    const Eigen::VectorXf f = env->features();
    if (f.size() != spec.feature_dim)
      return "features() has " + std::to_string(f.size()) + " values, spec says " +
             std::to_string(spec.feature_dim);
    if (!f.allFinite()) return "features() not finite";
    if (static_cast<int>(env->task_param().size()) != spec.task_param_dim)
      return "task_param() has " + std::to_string(env->task_param().size()) +
             " values, spec says " + std::to_string(spec.task_param_dim);
    if (env->steps() != static_cast<int>(t.actions.size()))
      return "steps() says " + std::to_string(env->steps()) + " after " +
             std::to_string(t.actions.size()) + " steps";
    return "";
  });

  check("same seed, same episode", [&]() -> std::string {
    auto env = suite.make_env();
    core::Rng r1 = rng.split(3), r2 = rng.split(3);
    const Trace a = run_random(*env, demo_task(demo), 11, r1, max_steps);
    const Trace b = run_random(*env, demo_task(demo), 11, r2, max_steps);
    return first_difference(a, b);
  });

  check("replay", [&]() -> std::string {
    // An episode, replayed by a fresh env and by one that ran another task in between, must
    // come out the same bit for bit (exact resume rebuilds an episode in progress this way).
    auto env = suite.make_env();
    core::Rng r = rng.split(4);
    const Trace original = run_random(*env, demo_task(demo), 13, r, max_steps);
    auto fresh = suite.make_env();
    std::string d =
        first_difference(original, replay(*fresh, demo_task(demo), 13, original.actions));
    if (!d.empty()) return "a fresh env: " + d;
    core::Rng r2 = rng.split(5);
    run_random(*env, demo_task(other), 17, r2, max_steps);
    d = first_difference(original, replay(*env, demo_task(demo), 13, original.actions));
    return d.empty() ? "" : "after another episode: " + d;
  });

  check("clipping", [&]() -> std::string {
    // An action beyond the bounds acts as the bound itself.
    auto a = suite.make_env(), b = suite.make_env();
    for (int side = 0; side < 2; ++side) {
      Eigen::VectorXf bound(spec.action_dim), beyond(spec.action_dim);
      for (int i = 0; i < spec.action_dim; ++i) {
        const auto k = static_cast<size_t>(i);
        const double lo = spec.action_low[k], hi = spec.action_high[k];
        bound[i] = static_cast<float>(side ? hi : lo);
        beyond[i] = static_cast<float>(side ? hi + 10 * (hi - lo) : lo - 10 * (hi - lo));
      }
      a->reset(demo_task(demo), 19);
      b->reset(demo_task(demo), 19);
      const StepResult ra = a->step(bound), rb = b->step(beyond);
      Trace ta, tb;
      ta.observations = {ra.observation};
      tb.observations = {rb.observation};
      const std::string d = first_difference(ta, tb);
      if (!d.empty()) return std::string(side ? "above" : "below") + " the bounds: " + d;
    }
    return "";
  });

  check("non-finite actions refused", [&]() -> std::string {
    auto env = suite.make_env();
    for (const float bad : {NAN, INFINITY, -INFINITY}) {
      env->reset(demo_task(demo), 23);
      Eigen::VectorXf a = Eigen::VectorXf::Zero(spec.action_dim);
      a[0] = bad;
      try {
        env->step(a);
        return "step() accepted an action of " + std::to_string(bad);
      } catch (const core::Error&) {
      }
    }
    return "";
  });

  check("no step after the end", [&]() -> std::string {
    auto env = suite.make_env();
    core::Rng r = rng.split(6);
    const Trace t = run_random(*env, demo_task(demo), 29, r, 100000);
    if (!t.ended) return "an episode of random actions did not end in 100000 steps";
    try {
      env->step(Eigen::VectorXf::Zero(spec.action_dim));
    } catch (const core::Error&) {
      return "";
    }
    return "step() after the episode ended did not raise an Error";
  });

  check("restoring demo states", [&]() -> std::string {
    // start_state(demo, k, 0) in the world as the demo was recorded (no task.demo) starts at
    // the demo's observation k, up to float rounding of the recorded state.
    auto env = suite.make_env();
    core::Rng r = rng.split(7);
    for (int k : {0, demo.length() / 2, demo.length() - 1}) {
      const std::vector<double> start = env->start_state(demo, k, 0.0, r);
      if (start.empty()) {
        report.notes.push_back("start_state() is empty: episodes start at the demo's first state");
        return "";
      }
      Task t;
      t.info = demo.task;
      t.start = start;
      const Eigen::VectorXf o = env->reset(t, 31);
      const Eigen::VectorXf want = demo.observations.row(k).transpose();
      if (o.size() != want.size()) return "observation size differs";
      for (Eigen::Index i = 0; i < o.size(); ++i)
        if (!(std::abs(o[i] - want[i]) <= 1e-4f * (1.0f + std::abs(want[i])))) {
          std::ostringstream m;
          m.precision(9);
          m << "demo step " << k << ": observation[" << i << "] is " << o[i] << ", the demo's "
            << want[i];
          return m.str();
        }
    }
    return "";
  });

  check("drawing", [&]() -> std::string {
    auto env = suite.make_env();
    core::Rng r = rng.split(8);
    run_random(*env, demo_task(demo), 37, r, 20);
    const core::Box world = suite.picture_world();
    if (!(world.x1 > world.x0 && world.y1 > world.y0)) return "picture_world() is empty";
    core::MatrixRF path(2, spec.feature_dim);
    path.row(0) = demo.features.row(0);
    path.row(1) = env->features().transpose();
    core::Canvas canvas(320, 320, world);
    suite.draw(canvas, *env, demo, path, "conformance");
    if (!picture.empty()) {
      canvas.save(picture);
      std::error_code ec;
      if (std::filesystem::file_size(picture, ec) == 0 || ec) return "the saved picture is empty";
    }
    return "";
  });
  return report;
}

}  // namespace itorl::envs
