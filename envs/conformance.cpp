#include "envs/conformance.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "core/canvas.h"
#include "core/error.h"
#include "core/rng.h"

namespace itorl::envs {
namespace {

// An episode as observed: every observation (the reset's first) and features, each step's
// reward and flags, and the first broken promise of a step ("" if none).
struct Trace {
  std::vector<Eigen::VectorXf> observations, features;
  std::vector<Eigen::VectorXf> actions;
  std::vector<double> rewards;
  std::vector<int> flags;  // terminated + 2 · truncated + 4 · success + 8 · failed
  bool ended = false;
  std::string problem;
};

// Steps `env` with `next(k)` until the episode ends or `max_steps` pass, checking every step.
Trace run(Env& env, const Task& task, uint64_t seed, int max_steps,
          const std::function<Eigen::VectorXf(int)>& next) {
  Trace t;
  t.observations.push_back(env.reset(task, seed));
  t.features.push_back(env.features());
  for (int k = 0; k < max_steps; ++k) {
    const Eigen::VectorXf a = next(k);
    const StepResult r = env.step(a);
    t.actions.push_back(a);
    t.observations.push_back(r.observation);
    t.features.push_back(env.features());
    t.rewards.push_back(r.reward);
    t.flags.push_back(r.terminated + 2 * r.truncated + 4 * r.info.success + 8 * r.info.failed);
    if (t.problem.empty()) {
      const std::string at = "step " + std::to_string(k + 1) + ": ";
      if (!std::isfinite(r.reward)) t.problem = at + "reward not finite";
      if (r.terminated && r.truncated)
        t.problem = at + "terminated and truncated at once (truncation is the time limit only)";
      if ((r.info.success || r.info.failed) && !r.terminated)
        t.problem = at + "success or failure without terminated";
      if (r.info.success && r.info.failed) t.problem = at + "success and failure at once";
    }
    if (r.terminated || r.truncated) {
      t.ended = true;
      break;
    }
  }
  return t;
}

Eigen::VectorXf random_action(const EnvSpec& spec, core::Rng& rng) {
  Eigen::VectorXf a(spec.action_dim);
  for (int i = 0; i < spec.action_dim; ++i)
    a[i] = static_cast<float>(rng.uniform(spec.action_low[static_cast<size_t>(i)],
                                          spec.action_high[static_cast<size_t>(i)]));
  return a;
}

Trace run_random(Env& env, const Task& task, uint64_t seed, core::Rng& rng, int max_steps) {
  return run(env, task, seed, max_steps, [&](int) { return random_action(env.spec(), rng); });
}

Trace replay(Env& env, const Task& task, uint64_t seed,
             const std::vector<Eigen::VectorXf>& actions) {
  return run(env, task, seed, static_cast<int>(actions.size()),
             [&](int k) { return actions[static_cast<size_t>(k)]; });
}

// "" when the vectors agree (bit for bit when tolerance is 0), else where they first differ.
std::string vector_difference(const std::string& what, const Eigen::VectorXf& x,
                              const Eigen::VectorXf& y, float tolerance) {
  if (x.size() != y.size())
    return what + " has " + std::to_string(x.size()) + " values, then " + std::to_string(y.size());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const bool same = tolerance == 0 ? (x[i] == y[i] || (std::isnan(x[i]) && std::isnan(y[i])))
                                     : std::abs(x[i] - y[i]) <= tolerance * (1 + std::abs(y[i]));
    if (!same) {
      std::ostringstream m;
      m.precision(9);
      m << what << "[" << i << "] is " << x[i] << ", expected " << y[i];
      return m.str();
    }
  }
  return "";
}

// "" when two episodes agree in everything observed, bit for bit.
std::string first_difference(const Trace& a, const Trace& b) {
  if (a.observations.size() != b.observations.size())
    return "the episodes last " + std::to_string(a.observations.size() - 1) + " and " +
           std::to_string(b.observations.size() - 1) + " steps";
  for (size_t k = 0; k < a.observations.size(); ++k) {
    const std::string at = "step " + std::to_string(k) + ": ";
    std::string d = vector_difference(at + "observation", b.observations[k], a.observations[k], 0);
    if (d.empty()) d = vector_difference(at + "features", b.features[k], a.features[k], 0);
    if (!d.empty()) return d;
    if (k > 0 && (a.rewards[k - 1] != b.rewards[k - 1] || a.flags[k - 1] != b.flags[k - 1]))
      return at + "reward or terminated/truncated/success/failed differ";
  }
  return "";
}

Task demo_task(const core::Demo& demo) {
  Task t;
  t.info = demo.task;
  t.demo = &demo;
  return t;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

std::string conformance_preset(const Domain& domain) {
  const auto& p = domain.presets;
  return std::find(p.begin(), p.end(), "tiny") != p.end() ? "tiny" : p.back();
}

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
    return failure.empty();
  };
  if (demos.demos.empty()) {
    report.failures.push_back({"demos", "the suite generated no demo"});
    return report;
  }
  const EnvSpec& spec = suite.spec();
  const core::Demo& demo = demos.demos.front();
  const core::Demo& other = demos.demos.back();
  const int max_steps = 400;
  const float rounding = 1e-4f;  // a demo's states are stored as float
  core::Rng rng = core::Rng(seed).split(1);

  const bool spec_ok = check("spec", [&]() -> std::string {
    validate(spec, "suite " + suite.name());
    const auto env = suite.make_env();
    if (!same_spec(env->spec(), spec)) return "the env's spec differs from the suite's";
    const auto& d = demos.spec;
    if (d.observation_dim != spec.observation_dim || d.action_dim != spec.action_dim ||
        d.feature_dim != spec.feature_dim || d.task_param_dim != spec.task_param_dim ||
        d.feature_names != spec.feature_names)
      return "the generated demo set's dimensions differ from the suite's spec";
    demos.validate("generated demos");
    return "";
  });
  if (!spec_ok) return report;  // the other checks rely on the spec (bounds, dimensions)

  check("dimensions and finiteness", [&]() -> std::string {
    auto env = suite.make_env();
    core::Rng r = rng.split(2);
    const Trace t = run_random(*env, demo_task(demo), 7, r, max_steps);
    if (!t.problem.empty()) return t.problem;
    for (size_t k = 0; k < t.observations.size(); ++k) {
      const auto& o = t.observations[k];
      const auto& f = t.features[k];
      const std::string at = "step " + std::to_string(k) + ": ";
      if (o.size() != spec.observation_dim)
        return at + "observation has " + std::to_string(o.size()) + " values, spec says " +
               std::to_string(spec.observation_dim);
      if (!o.allFinite()) return at + "observation not finite";
      if (f.size() != spec.feature_dim)
        return at + "features() has " + std::to_string(f.size()) + " values, spec says " +
               std::to_string(spec.feature_dim);
      if (!f.allFinite()) return at + "features() not finite";
    }
    if (static_cast<int>(env->task_param().size()) != spec.task_param_dim)
      return "task_param() has " + std::to_string(env->task_param().size()) +
             " values, spec says " + std::to_string(spec.task_param_dim);
    if (env->steps() != static_cast<int>(t.actions.size()))
      return "steps() says " + std::to_string(env->steps()) + " after " +
             std::to_string(t.actions.size()) + " steps";
    return "";
  });

  check("the demos replay in the env", [&]() -> std::string {
    // The expert's actions from the demo's task, in the world as it was recorded (no task.demo),
    // give the demo's observations and features: the demos are this env's.
    auto env = suite.make_env();
    Task t;
    t.info = demo.task;
    std::vector<Eigen::VectorXf> actions;
    for (int k = 0; k < demo.length(); ++k) actions.push_back(demo.actions.row(k).transpose());
    const Trace r = replay(*env, t, 0, actions);
    if (r.observations.size() != static_cast<size_t>(demo.length()) + 1)
      return "the episode ended after " + std::to_string(r.observations.size() - 1) +
             " of the demo's " + std::to_string(demo.length()) + " steps";
    for (size_t k = 0; k < r.observations.size(); ++k) {
      const auto i = static_cast<Eigen::Index>(k);
      const std::string at = "step " + std::to_string(k) + ": ";
      std::string d = vector_difference(at + "observation", r.observations[k],
                                        demo.observations.row(i).transpose(), rounding);
      if (d.empty())
        d = vector_difference(at + "features", r.features[k], demo.features.row(i).transpose(),
                              rounding);
      if (!d.empty()) return d;
    }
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
    // come out the same bit for bit (exact resume rebuilds an episode in progress this way),
    // from the demo's start and from a restored, noisy demo state as training starts them.
    for (int from_state = 0; from_state < 2; ++from_state) {
      auto env = suite.make_env();
      Task task = demo_task(demo);
      if (from_state) {
        core::Rng r = rng.split(9);
        task.start = env->start_state(demo, demo.length() / 2, 0.1, r);
        if (task.start.empty()) break;  // the env never restores states
      }
      const std::string from = from_state ? " (from a restored state)" : "";
      core::Rng r = rng.split(4);
      const Trace original = run_random(*env, task, 13, r, max_steps);
      auto fresh = suite.make_env();
      std::string d = first_difference(original, replay(*fresh, task, 13, original.actions));
      if (!d.empty()) return "a fresh env" + from + ": " + d;
      core::Rng r2 = rng.split(5);
      run_random(*env, demo_task(other), 17, r2, max_steps);
      d = first_difference(original, replay(*env, task, 13, original.actions));
      if (!d.empty()) return "after another episode" + from + ": " + d;
    }
    return "";
  });

  check("clipping", [&]() -> std::string {
    // An action beyond the bounds acts as the bound itself.
    for (int side = 0; side < 2; ++side) {
      Eigen::VectorXf bound(spec.action_dim), beyond(spec.action_dim);
      for (int i = 0; i < spec.action_dim; ++i) {
        const auto k = static_cast<size_t>(i);
        const double lo = spec.action_low[k], hi = spec.action_high[k];
        bound[i] = static_cast<float>(side ? hi : lo);
        beyond[i] = static_cast<float>(side ? hi + 10 * (hi - lo) : lo - 10 * (hi - lo));
      }
      auto a = suite.make_env(), b = suite.make_env();
      const Trace ta = run(*a, demo_task(demo), 19, 3, [&](int) { return bound; });
      const Trace tb = run(*b, demo_task(demo), 19, 3, [&](int) { return beyond; });
      const std::string d = first_difference(ta, tb);
      if (!d.empty()) return std::string(side ? "above" : "below") + " the bounds: " + d;
    }
    return "";
  });

  check("non-finite actions refused", [&]() -> std::string {
    auto env = suite.make_env();
    for (const float bad : {NAN, INFINITY, -INFINITY})
      for (int i = 0; i < spec.action_dim; ++i) {
        env->reset(demo_task(demo), 23);
        Eigen::VectorXf a = Eigen::VectorXf::Zero(spec.action_dim);
        a[i] = bad;
        try {
          env->step(a);
          return "step() accepted " + std::to_string(bad) + " in action[" + std::to_string(i) + "]";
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
    // the demo's observation and features k, up to float rounding of the recorded state.
    auto env = suite.make_env();
    core::Rng r = rng.split(7);
    for (const core::Demo* d : {&demo, &other})
      for (int k : {0, d->length() / 2, d->length() - 1}) {
        const std::vector<double> start = env->start_state(*d, k, 0.0, r);
        if (start.empty()) {
          report.notes.push_back(
              "start_state() is empty: episodes start at the demo's first state");
          return "";
        }
        Task t;
        t.info = d->task;
        t.start = start;
        const Eigen::VectorXf o = env->reset(t, 31);
        const auto i = static_cast<Eigen::Index>(k);
        const std::string at = "demo step " + std::to_string(k) + ": ";
        std::string diff =
            vector_difference(at + "observation", o, d->observations.row(i).transpose(), rounding);
        if (diff.empty())
          diff = vector_difference(at + "features", env->features(), d->features.row(i).transpose(),
                                   rounding);
        if (!diff.empty()) return diff;
      }
    return "";
  });

  check("noisy training starts", [&]() -> std::string {
    // start_state(demo, k, σ) with the default σ perturbs the start (the paper's App. C.2; every
    // evaluation start is perturbed, so a domain that ignores σ trains on easier starts than it
    // is judged on) at some step of a demo, and is a pure function of the rng's state; noise 0
    // draws nothing (so train.start_noise 0 keeps a run's draws as they were).
    auto env = suite.make_env();
    core::Rng r = rng.split(10);
    bool moved = false;
    for (const core::Demo* d : {&demo, &other})
      for (int k : {0, d->length() / 2, d->length() - 1}) {
        const core::Rng unused = r;
        const std::vector<double> exact = env->start_state(*d, k, 0.0, r);
        if (exact.empty()) return "";  // the env never restores states (noted above)
        core::Rng a = r, b = unused;
        if (a.next() != b.next())
          return "demo step " + std::to_string(k) + ": start_state() with noise 0 drew from rng";
        const core::Rng before = r;
        const std::vector<double> noisy = env->start_state(*d, k, kStartNoiseUnit, r);
        core::Rng again = before;
        if (env->start_state(*d, k, kStartNoiseUnit, again) != noisy)
          return "demo step " + std::to_string(k) +
                 ": two draws from the same rng state gave different starts";
        moved = moved || noisy != exact;
      }
    return moved ? ""
                 : "start_state() with noise " + core::format_number(kStartNoiseUnit) +
                       " returned the exact demo state at every step tried: the noise is ignored";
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
    core::Canvas canvas(320, 320, world), blank(320, 320, world);
    suite.draw(canvas, *env, demo, path, suite.name() + ": conformance check, a random episode");
    blank.clear();
    // Compared as PNG files: a draw() that draws nothing saves the blank canvas.
    static std::atomic<int> count{0};
    const std::string stem =
        (std::filesystem::temp_directory_path() /
         ("itorl-conformance-" + std::to_string(getpid()) + "-" + std::to_string(count++)))
            .string();
    const std::string drawn = picture.empty() ? stem + "-drawn.png" : picture;
    const std::string empty = stem + "-blank.png";
    canvas.save(drawn);
    blank.save(empty);
    const bool same = read_bytes(drawn) == read_bytes(empty);
    std::error_code ec;
    std::filesystem::remove(empty, ec);
    if (picture.empty()) std::filesystem::remove(drawn, ec);
    return same ? "draw() drew nothing (the picture is a blank canvas)" : "";
  });
  return report;
}

}  // namespace itorl::envs
