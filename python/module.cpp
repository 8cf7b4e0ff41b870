// The Python module itorl._itorl (imported by the package itorl, python/itorl/__init__.py):
// envs with Gymnasium's API, a batched env stepped on C++ threads, demo files as NumPy arrays,
// trained imitators, and training through the run layer's door (experiment::train_run).
//
// Every core::Error crosses as itorl.Error with the same one-line message; any other C++
// exception as RuntimeError. The GIL is released while C++ works (demo generation, stepping,
// acting, training); nothing here touches Python without it.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "algos/imitator.h"
#include "algos/policy.h"
#include "algos/policy_file.h"
#include "algos/run_networks.h"
#include "algos/trainer.h"
#include "core/config.h"
#include "core/demo.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "core/json_text.h"
#include "envs/registry.h"
#include "experiment/config_schema.h"
#include "experiment/run_demos.h"
#include "experiment/services.h"
#include "experiment/train_run.h"
#include "python/gym_env.h"

namespace py = pybind11;
using namespace itorl;

namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// ---- JSON and arrays ----------------------------------------------------------------------

py::object from_json(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

nlohmann::json to_json(py::handle o, const std::string& what) {
  std::string text;
  try {
    // NumPy's scalars and arrays as the numbers and lists they hold (a seed drawn with NumPy).
    const py::cpp_function plain([](py::handle x) -> py::object {
      if (py::hasattr(x, "tolist")) return x.attr("tolist")();
      throw py::type_error(std::string(Py_TYPE(x.ptr())->tp_name) +
                           " is not a number, string, list or dict");
    });
    text = py::module_::import("json")
               .attr("dumps")(o, py::arg("default") = plain, py::arg("allow_nan") = false)
               .cast<std::string>();
  } catch (py::error_already_set& e) {
    throw core::Error("", what, std::string("not JSON-serialisable: ") + e.what());
  }
  return core::parse_json(text, "", what);
}

py::array_t<float> array(const core::MatrixRF& m) {
  py::array_t<float> a({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  if (m.size() > 0) std::memcpy(a.mutable_data(), m.data(), sizeof(float) * m.size());
  return a;
}

py::array_t<double> array(const core::MatrixRD& m) {
  py::array_t<double> a({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  if (m.size() > 0) std::memcpy(a.mutable_data(), m.data(), sizeof(double) * m.size());
  return a;
}

template <class T>
py::array_t<T> vector(const T* data, size_t n) {
  py::array_t<T> a(static_cast<py::ssize_t>(n));
  if (n > 0) std::memcpy(a.mutable_data(), data, sizeof(T) * n);
  return a;
}

py::array_t<float> vector(const Eigen::VectorXf& v) {
  return vector(v.data(), static_cast<size_t>(v.size()));
}

py::array bools(const std::vector<uint8_t>& v) {
  py::array_t<bool> a(static_cast<py::ssize_t>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) a.mutable_data()[i] = v[i] != 0;
  return a;
}

// `o` as a (rows, cols) float matrix; an Error names `what` and the shape expected. cols -1:
// any. A 1-D array is one row when `one_row`.
core::MatrixRF matrix(py::handle o, const std::string& what, Eigen::Index cols,
                      bool one_row = false) {
  FloatArray a;
  try {
    a = FloatArray::ensure(o);
  } catch (py::error_already_set&) {
  }
  if (!a) throw core::Error("", what, "expected an array of numbers");
  if (one_row && a.ndim() == 1) {
    if (cols >= 0 && a.shape(0) != cols)
      throw core::Error(
          "", what,
          "expected " + std::to_string(cols) + " values, got " + std::to_string(a.shape(0)));
    core::MatrixRF m(1, a.shape(0));
    if (m.size() > 0) std::memcpy(m.data(), a.data(), sizeof(float) * m.size());
    return m;
  }
  if (a.ndim() != 2 || (cols >= 0 && a.shape(1) != cols))
    throw core::Error("", what,
                      "expected shape (n, " + (cols >= 0 ? std::to_string(cols) : "k") + "), got " +
                          std::to_string(a.ndim()) + " dimensions" +
                          (a.ndim() == 2 ? " of (" + std::to_string(a.shape(0)) + ", " +
                                               std::to_string(a.shape(1)) + ")"
                                         : ""));
  core::MatrixRF m(a.shape(0), a.shape(1));
  if (m.size() > 0) std::memcpy(m.data(), a.data(), sizeof(float) * m.size());
  return m;
}

// ---- demos as dicts -------------------------------------------------------------------------

std::string report_split(const std::string& split) {
  return split == core::kSplitTrain ? "seen" : split;
}

py::dict demo_dict(const core::Demo& d, int index) {
  py::dict out;
  out["index"] = index;
  out["split"] = d.task.split;
  out["map_id"] = d.task.map_id;
  out["map_seed"] = d.task.map_seed;
  out["start"] = d.task.start;
  out["goal"] = d.task.goal;
  out["task_param"] = vector(d.task.task_param.data(), d.task.task_param.size());
  out["observations"] = array(d.observations);
  out["actions"] = array(d.actions);
  out["features"] = array(d.features);
  out["rewards"] = vector(d.rewards.data(), d.rewards.size());
  out["terminations"] = bools(d.terminations);
  out["truncations"] = bools(d.truncations);
  out["env_states"] = array(d.env_states);
  return out;
}

template <class T>
T item(const py::dict& d, const char* key, const std::string& what, T fallback) {
  if (!d.contains(key)) return fallback;
  try {
    return d[key].cast<T>();
  } catch (const py::cast_error&) {
    throw core::Error("", what + "." + key, "has the wrong type");
  }
}

std::vector<uint8_t> flags(const py::dict& d, const char* key, const std::string& what, size_t n) {
  if (!d.contains(key)) return std::vector<uint8_t>(n, 0);
  // Bools, or whole numbers 0 and 1: a cast would turn 2 into a flag the reader refuses and 0.5
  // into False.
  const auto given = py::array::ensure(d[key]);
  const char kind = given ? given.dtype().kind() : '?';
  if (!given || given.ndim() != 1 || (kind != 'b' && kind != 'i' && kind != 'u'))
    throw core::Error("", what + "." + key, "expected a 1-D array of T bools (or 0 and 1)");
  const auto wide = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(given);
  std::vector<uint8_t> out(static_cast<size_t>(wide.shape(0)));
  for (size_t t = 0; t < out.size(); ++t) {
    const int64_t f = wide.data()[t];
    if (f != 0 && f != 1)
      throw core::Error("", what + "." + key,
                        "expected 0 or 1, got " + std::to_string(f) + " at " + std::to_string(t));
    out[t] = static_cast<uint8_t>(f);
  }
  return out;
}

core::Demo demo_from(py::handle o, const std::string& what) {
  if (!py::isinstance<py::dict>(o))
    throw core::Error("", what, "expected a dict (itorl.read_demos' form)");
  const py::dict d = py::reinterpret_borrow<py::dict>(o);
  for (const char* key : {"observations", "actions"})
    if (!d.contains(key)) throw core::Error("", what + "." + key, "missing");
  core::Demo demo;
  demo.observations = matrix(d["observations"], what + ".observations", -1);
  demo.actions = matrix(d["actions"], what + ".actions", -1);
  const auto T = static_cast<size_t>(demo.actions.rows());
  demo.features =
      d.contains("features") ? matrix(d["features"], what + ".features", -1) : core::MatrixRF(0, 0);
  demo.task.split = item<std::string>(d, "split", what, core::kSplitTrain);
  if (demo.task.split == "seen") demo.task.split = core::kSplitTrain;
  demo.task.map_id = item<int>(d, "map_id", what, 0);
  demo.task.map_seed = item<uint64_t>(d, "map_seed", what, 0);
  demo.task.start = item<std::vector<double>>(d, "start", what, {});
  demo.task.goal = item<std::vector<double>>(d, "goal", what, {});
  if (d.contains("task_param")) {
    const core::MatrixRF w = matrix(d["task_param"], what + ".task_param", -1, true);
    demo.task.task_param.assign(w.data(), w.data() + w.size());
  }
  if (d.contains("rewards")) {
    const auto r = DoubleArray::ensure(d["rewards"]);
    if (!r || r.ndim() != 1) throw core::Error("", what + ".rewards", "expected a 1-D array");
    demo.rewards.assign(r.data(), r.data() + r.shape(0));
  } else {
    demo.rewards.assign(T, 0.0);
  }
  demo.terminations = flags(d, "terminations", what, T);
  demo.truncations = flags(d, "truncations", what, T);
  if (d.contains("env_states")) {
    const auto e = DoubleArray::ensure(d["env_states"]);
    if (!e || e.ndim() != 2) throw core::Error("", what + ".env_states", "expected (T+1, E)");
    demo.env_states.resize(e.shape(0), e.shape(1));
    if (demo.env_states.size() > 0)
      std::memcpy(demo.env_states.data(), e.data(), sizeof(double) * demo.env_states.size());
  }
  return demo;
}

py::dict demo_set_dict(const core::DemoSet& set) {
  py::dict out;
  out["spec"] = from_json(nlohmann::json{{"suite", set.spec.suite},
                                         {"env_options", set.spec.env_options},
                                         {"observation_dim", set.spec.observation_dim},
                                         {"action_dim", set.spec.action_dim},
                                         {"feature_dim", set.spec.feature_dim},
                                         {"task_param_dim", set.spec.task_param_dim},
                                         {"feature_names", set.spec.feature_names},
                                         {"provenance", set.spec.provenance}});
  for (const auto& split : core::split_names()) {
    const std::vector<int> indices = set.indices(split);
    if (indices.empty()) continue;
    py::list demos;
    for (const int i : indices) demos.append(demo_dict(set.demos[static_cast<size_t>(i)], i));
    out[py::str(split)] = demos;
  }
  return out;
}

core::DemoSet demo_set_from(const std::string& path, const py::dict& spec_in, py::handle demos) {
  core::DemoSet set;
  const nlohmann::json spec = to_json(spec_in, "spec");
  try {
    set.spec.suite = spec.at("suite").get<std::string>();
    set.spec.observation_dim = spec.at("observation_dim").get<int>();
    set.spec.action_dim = spec.at("action_dim").get<int>();
    set.spec.feature_dim = spec.at("feature_dim").get<int>();
    set.spec.task_param_dim = spec.value("task_param_dim", 0);
    set.spec.feature_names = spec.at("feature_names").get<std::vector<std::string>>();
    set.spec.env_options = spec.value("env_options", nlohmann::json::object());
    set.spec.provenance = spec.value("provenance", nlohmann::json::object());
  } catch (const nlohmann::json::exception& e) {
    throw core::Error(path, "spec",
                      std::string("expected suite, observation_dim, action_dim, feature_dim, "
                                  "feature_names (and task_param_dim, env_options): ") +
                          e.what());
  }
  // A list in file order, or read_demos' dict of splits (file order from each demo's index).
  std::vector<std::pair<int64_t, core::Demo>> ordered;
  const auto take = [&](py::handle d, const std::string& what, const char* split) {
    core::Demo demo = demo_from(d, what);
    if (split) demo.task.split = split;
    const py::dict dict = py::reinterpret_borrow<py::dict>(d);
    const int64_t index = item<int64_t>(dict, "index", what, static_cast<int64_t>(ordered.size()));
    ordered.emplace_back(index, std::move(demo));
  };
  if (py::isinstance<py::dict>(demos)) {
    const py::dict splits = py::reinterpret_borrow<py::dict>(demos);
    for (const auto& [key, value] : splits) {
      const std::string name = py::str(key);
      if (name == "spec") continue;
      const std::string split = name == "seen" ? core::kSplitTrain : name;
      int k = 0;
      for (const auto d : value) take(d, name + "[" + std::to_string(k++) + "]", split.c_str());
    }
  } else {
    int k = 0;
    for (const auto d : demos) take(d, "demos[" + std::to_string(k++) + "]", nullptr);
  }
  std::stable_sort(ordered.begin(), ordered.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& [index, demo] : ordered) set.demos.push_back(std::move(demo));
  set.validate(path);
  return set;
}

// ---- making envs ----------------------------------------------------------------------------

struct Made {
  std::shared_ptr<const envs::TaskSuite> suite;
  std::shared_ptr<const core::DemoSet> demos;
  nlohmann::json config;
};

// "key=value" assignments for options given as Python keywords: a dict value is a section
// ({"suite": {"maps": 2}} → suite.maps=2), a dotted key is one key, any other key is one of the
// suite's domain section (view_length=2 → maze.view_length=2), or a top-level key when
// `domain` is "" (itorl.train's config: threads=1).
void add_sets(std::vector<std::string>& sets, const std::string& prefix, py::handle value,
              const std::string& domain) {
  if (py::isinstance<py::dict>(value)) {
    for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(value))
      add_sets(sets, prefix + "." + std::string(py::str(k)), v, domain);
    return;
  }
  std::string key = prefix;
  if (key.find('.') == std::string::npos && !domain.empty()) key = domain + "." + key;
  sets.push_back(key + "=" + to_json(value, key).dump());
}

Made make_made(const std::string& name, const std::string& preset, uint64_t seed,
               const std::optional<std::string>& demos, const py::dict& options) {
  const envs::Domain& domain = envs::SuiteRegistry::global().domain_of(name);
  std::vector<std::string> sets = {"suite.name=" + name, "seed=" + std::to_string(seed)};
  if (!preset.empty()) sets.push_back("suite.preset=" + preset);
  const size_t own = sets.size();
  for (const auto& [k, v] : options) add_sets(sets, py::str(k), v, domain.name);
  // The suite, its preset and the seed are make's own arguments: a keyword setting one too
  // would win without a word.
  for (size_t i = own; i < sets.size(); ++i)
    for (const std::string key : {"suite.name", "suite.preset", "seed"})
      if (sets[i].rfind(key + "=", 0) == 0)
        throw core::Error("", key,
                          "is an argument of make (name, preset, seed): give it there, not as a "
                          "keyword");
  Made made;
  py::gil_scoped_release unlocked;
  core::Config config = experiment::load_config("", sets);
  std::shared_ptr<core::DemoSet> from_file;
  if (demos) {
    from_file = std::make_shared<core::DemoSet>(core::read_demo_file(*demos));
    experiment::take_from_demo_file(config, *from_file, *demos, false);
  }
  experiment::check_config(config);
  made.demos = experiment::make_run_demos(config, false, from_file);
  made.suite =
      demos ? envs::make_suite(made.demos->spec, *demos) : envs::make_suite(config.values());
  made.config = config.values();
  return made;
}

py::object box(const std::vector<double>& low, const std::vector<double>& high,
               std::vector<py::ssize_t> shape) {
  return py::module_::import("itorl.spaces")
      .attr("Box")(vector(low.data(), low.size()), vector(high.data(), high.size()),
                   py::tuple(py::cast(shape)), py::module_::import("numpy").attr("float32"));
}

py::object observation_box(const envs::EnvSpec& spec, std::vector<py::ssize_t> shape) {
  const auto n = static_cast<size_t>(spec.observation_dim);
  return box(std::vector<double>(n, -INFINITY), std::vector<double>(n, INFINITY), shape);
}

// Gymnasium's reset options; a vector env's `demo` may be one place per env (into `places`).
python::ResetOptions reset_options(py::handle options, std::vector<int>* places = nullptr) {
  python::ResetOptions r;
  if (options.is_none()) return r;
  if (!py::isinstance<py::dict>(options))
    throw core::Error("", "options", "expected a dict (split, demo, start_step, start_noise)");
  for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(options)) {
    const std::string key = py::str(k);
    try {
      // Gymnasium's options are plain values; True is not the demo place 1.
      if (py::isinstance<py::bool_>(v)) throw py::cast_error();
      if (key == "split")
        r.split = v.cast<std::string>();
      else if (key == "demo" && places && !v.is_none())
        *places = v.cast<std::vector<int>>();
      else if (key == "demo")
        r.demo = v.is_none() ? -1 : v.cast<int>();
      else if (key == "start_step")
        r.start_step = v.cast<int>();
      else if (key == "start_noise")
        r.start_noise = v.cast<double>();
      else
        throw core::Error("", "options." + key,
                          "unknown (known: split, demo, start_step, start_noise)");
    } catch (const py::cast_error&) {
      throw core::Error("", "options." + key, "has the wrong type");
    }
  }
  return r;
}

// itorl.Env: one env with Gymnasium's API.
class Env {
 public:
  Env(Made made, std::optional<std::string> render_mode, int render_width)
      : made_(std::move(made)),
        env_(made_.suite, made_.demos, made_.config.value("seed", uint64_t{0})),
        render_mode_(std::move(render_mode)),
        render_width_(render_width) {
    if (render_mode_ && *render_mode_ != "rgb_array")
      throw core::Error("", "render_mode", "'" + *render_mode_ + "': only rgb_array");
    if (render_width_ < 16 || render_width_ > 8192)
      throw core::Error("", "render_width", "expected 16..8192 pixels");
    const envs::EnvSpec& s = env_.spec();
    observation_space_ = observation_box(s, {s.observation_dim});
    action_space_ = box(s.action_low, s.action_high, {s.action_dim});
  }

  py::tuple reset(std::optional<uint64_t> seed, py::handle options) {
    const python::ResetOptions o = reset_options(options);
    Eigen::VectorXf obs;
    {
      py::gil_scoped_release unlocked;
      obs = env_.reset(seed, o);
    }
    py::dict info;
    const core::Demo& d = env_.demo();
    info["split"] = report_split(d.task.split);
    info["demo"] = env_.demo_index();
    info["task_param"] = vector(env_.env().task_param().data(), env_.env().task_param().size());
    info["features"] = vector(env_.features(), static_cast<size_t>(env_.spec().feature_dim));
    return py::make_tuple(vector(obs), info);
  }

  py::tuple step(py::handle action) {
    const core::MatrixRF a = matrix(action, "action", env_.spec().action_dim, true);
    if (a.rows() != 1)
      throw core::Error("", "action",
                        "expected " + std::to_string(env_.spec().action_dim) + " values");
    envs::StepResult r;
    {
      py::gil_scoped_release unlocked;
      r = env_.step(Eigen::Map<const Eigen::VectorXf>(a.data(), a.cols()));
    }
    py::dict info;
    info["features"] = vector(env_.features(), static_cast<size_t>(env_.spec().feature_dim));
    info["success"] = r.info.success;
    info["failed"] = r.info.failed;
    info["outcome"] = env_.outcome();
    return py::make_tuple(vector(r.observation), r.reward, r.terminated, r.truncated, info);
  }

  py::object render() const {
    if (!render_mode_) return py::none();  // Gymnasium: drawing is asked for at make
    int height = 0;
    std::vector<uint8_t> rgb;
    {
      py::gil_scoped_release unlocked;
      rgb = env_.render(render_width_, &height);
    }
    py::array_t<uint8_t> out({static_cast<py::ssize_t>(height),
                              static_cast<py::ssize_t>(render_width_), py::ssize_t{3}});
    std::memcpy(out.mutable_data(), rgb.data(), rgb.size());
    return std::move(out);
  }

  // The benchmark's C++ side: K steps of actions (K, A), a reset (no options) after each
  // episode, all in C++; returns the seconds they took.
  double step_many(py::handle actions) {
    const core::MatrixRF a = matrix(actions, "actions", env_.spec().action_dim);
    py::gil_scoped_release unlocked;
    const auto start = std::chrono::steady_clock::now();
    for (Eigen::Index k = 0; k < a.rows(); ++k) {
      const envs::StepResult r = env_.step(a.row(k).transpose());
      if (r.terminated || r.truncated) env_.reset(std::nullopt, {});
    }
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  py::dict demo() const { return demo_dict(env_.demo(), env_.demo_index()); }
  // Made once (a large set is many arrays): the same dict at every access.
  py::object demos() {
    if (!demos_) demos_ = demo_set_dict(env_.demos());
    return demos_;
  }
  py::object config() const { return from_json(made_.config); }
  const std::string& suite() const { return made_.suite->name(); }
  const std::string& failure() const { return env_.spec().failure; }
  py::object observation_space() const { return observation_space_; }
  py::object action_space() const { return action_space_; }
  py::object render_mode() const {
    return render_mode_ ? py::object(py::str(*render_mode_)) : py::object(py::none());
  }
  std::vector<std::string> feature_names() const { return env_.spec().feature_names; }

 private:
  Made made_;
  python::GymEnv env_;
  std::optional<std::string> render_mode_;
  int render_width_;
  py::object demos_;
  py::object observation_space_, action_space_;
};

// itorl.VecEnv: N envs stepped together on C++ threads, stacked arrays in and out.
class VecEnv {
 public:
  VecEnv(Made made, int num_envs, int threads)
      : made_(std::move(made)),
        envs_(made_.suite, made_.demos, num_envs, made_.config.value("seed", uint64_t{0}),
              threads) {
    const envs::EnvSpec& s = envs_.spec();
    const auto n = static_cast<py::ssize_t>(num_envs);
    single_observation_space_ = observation_box(s, {s.observation_dim});
    single_action_space_ = box(s.action_low, s.action_high, {s.action_dim});
    observation_space_ =
        py::module_::import("itorl.spaces").attr("batch")(single_observation_space_, n);
    action_space_ = py::module_::import("itorl.spaces").attr("batch")(single_action_space_, n);
  }

  int num_envs() const { return envs_.size(); }

  py::tuple reset(std::optional<uint64_t> seed, py::handle options) {
    std::vector<int> places;
    const python::ResetOptions o = reset_options(options, &places);
    const auto n = static_cast<py::ssize_t>(envs_.size());
    py::array_t<float> obs({n, static_cast<py::ssize_t>(envs_.spec().observation_dim)});
    float* out = obs.mutable_data();
    {
      py::gil_scoped_release unlocked;
      envs_.reset(seed, o, places, out);
    }
    return py::make_tuple(obs, info(nullptr));
  }

  py::tuple step(py::handle actions) {
    const envs::EnvSpec& s = envs_.spec();
    const core::MatrixRF a = matrix(actions, "actions", s.action_dim);
    if (a.rows() != envs_.size())
      throw core::Error(
          "", "actions",
          "expected " + std::to_string(envs_.size()) + " rows, got " + std::to_string(a.rows()));
    const auto n = static_cast<py::ssize_t>(envs_.size());
    py::array_t<float> obs({n, static_cast<py::ssize_t>(s.observation_dim)});
    py::array_t<double> rewards(n);
    py::array_t<bool> terminated(n), truncated(n), reset(n);
    float* o = obs.mutable_data();
    double* r = rewards.mutable_data();
    // numpy's bool is one byte, 0 or 1.
    auto* te = reinterpret_cast<uint8_t*>(terminated.mutable_data());
    auto* tr = reinterpret_cast<uint8_t*>(truncated.mutable_data());
    auto* re = reinterpret_cast<uint8_t*>(reset.mutable_data());
    {
      py::gil_scoped_release unlocked;
      envs_.step(a.data(), o, r, te, tr, re);
    }
    return py::make_tuple(obs, rewards, terminated, truncated, info(&reset));
  }

  // The benchmark's C++ side: K batched steps of actions (K, N, A) into buffers allocated
  // once, all in C++; returns the seconds they took.
  double step_many(py::handle actions) {
    const envs::EnvSpec& s = envs_.spec();
    const auto a = FloatArray::ensure(actions);
    if (!a || a.ndim() != 3 || a.shape(1) != envs_.size() || a.shape(2) != s.action_dim)
      throw core::Error("", "actions", "expected shape (k, num_envs, A)");
    const auto n = static_cast<size_t>(envs_.size());
    std::vector<float> obs(n * static_cast<size_t>(s.observation_dim));
    std::vector<double> rewards(n);
    std::vector<uint8_t> te(n), tr(n), re(n);
    const float* data = a.data();
    const auto K = a.shape(0);
    const auto stride = static_cast<ptrdiff_t>(n) * s.action_dim;
    py::gil_scoped_release unlocked;
    const auto start = std::chrono::steady_clock::now();
    for (py::ssize_t k = 0; k < K; ++k)
      envs_.step(data + k * stride, obs.data(), rewards.data(), te.data(), tr.data(), re.data());
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  py::dict demo(int i) {
    check(i);
    return demo_dict(envs_.env(i).demo(), envs_.env(i).demo_index());
  }
  std::string outcome(int i) {
    check(i);
    return envs_.env(i).outcome();
  }
  py::object config() const { return from_json(made_.config); }
  const std::string& suite() const { return made_.suite->name(); }

  py::object single_observation_space_, single_action_space_, observation_space_, action_space_;

 private:
  void check(int i) const {
    if (i < 0 || i >= envs_.size())
      throw core::Error(
          "", "env",
          std::to_string(i) + " is not one of the " + std::to_string(envs_.size()) + " envs");
  }
  // Per env: its demo's index, the features and ω (the same arrays for every env: no per-env
  // Python objects); `reset`: which envs this step reset.
  py::dict info(py::array_t<bool>* reset) {
    const envs::EnvSpec& s = envs_.spec();
    const auto n = static_cast<py::ssize_t>(envs_.size());
    py::array_t<int64_t> demo(n);
    py::array_t<float> features({n, static_cast<py::ssize_t>(s.feature_dim)});
    py::array_t<float> omega({n, static_cast<py::ssize_t>(s.task_param_dim)});
    for (int i = 0; i < envs_.size(); ++i) {
      const python::GymEnv& e = envs_.env(i);
      demo.mutable_data()[i] = e.demo_index();
      std::memcpy(features.mutable_data() + static_cast<ptrdiff_t>(i) * s.feature_dim, e.features(),
                  sizeof(float) * static_cast<size_t>(s.feature_dim));
      const std::vector<float>& w = e.env().task_param();
      if (!w.empty())
        std::memcpy(omega.mutable_data() + static_cast<ptrdiff_t>(i) * s.task_param_dim, w.data(),
                    sizeof(float) * w.size());
    }
    py::list outcome;  // how each env's episode ended at this step ("" while it runs)
    for (int i = 0; i < envs_.size(); ++i) outcome.append(envs_.env(i).outcome());
    py::dict out;
    out["demo"] = demo;
    out["features"] = features;
    out["task_param"] = omega;
    out["outcome"] = outcome;
    if (reset) out["reset"] = *reset;
    return out;
  }

  Made made_;
  python::GymVecEnv envs_;
};

// ---- training -------------------------------------------------------------------------------

// The signal that asked the training to stop (SIGINT, SIGTERM or SIGHUP), or 0.
volatile std::sig_atomic_t stop_signal = 0;
void on_stop_signal(int signal) {
  stop_signal = signal;
  algos::stop_requested().store(true);
}

// SIGINT, SIGTERM and SIGHUP stop a training with a checkpoint while this lives (as on the
// command line); the previous handlers (Python's) come back with its end.
class StopSignals {
 public:
  StopSignals() {
    stop_signal = 0;
    algos::stop_requested().store(false);
    struct sigaction action {};
    action.sa_handler = on_stop_signal;
    sigemptyset(&action.sa_mask);
    for (size_t i = 0; i < kCount; ++i) sigaction(kSignals[i], &action, &previous_[i]);
  }
  ~StopSignals() {
    for (size_t i = 0; i < kCount; ++i) sigaction(kSignals[i], &previous_[i], nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  static constexpr size_t kCount = 3;
  static constexpr int kSignals[kCount] = {SIGINT, SIGTERM, SIGHUP};
  struct sigaction previous_[kCount] {};
};

py::dict train(py::handle config, const std::string& run_dir, py::object callback,
               std::optional<double> minutes, bool resume) {
  std::vector<std::string> sets;
  std::string file;
  if (py::isinstance<py::str>(config)) {
    file = config.cast<std::string>();
    if (file.empty()) throw core::Error("", "config", "an empty path: give a JSON file or a dict");
  } else if (py::isinstance<py::dict>(config)) {
    for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(config))
      add_sets(sets, py::str(k), v, "");
  } else if (!config.is_none()) {
    throw core::Error("", "config", "expected a dict of config keys, a JSON file's path or None");
  } else if (!resume) {
    throw core::Error("", "config",
                      "None is for resume=True (the run's own config.json); a new run needs a "
                      "dict or a JSON file");
  }
  if (resume && !file.empty())
    throw core::Error("", "config",
                      "a resumed run uses its own config.json; give a dict to change keys");
  experiment::check_run_folder(run_dir, resume);
  core::Config c = resume ? experiment::load_run_config(run_dir + "/config.json", sets)
                          : experiment::load_config(file, sets);
  experiment::check_config(c);
  // As `itorl train`: a paper-size run only when asked for.
  if (!resume && file.empty())
    experiment::refuse_unchosen_run_size(
        c, sets, [](const std::string& p) { return "'suite.preset': '" + p + "'"; },
        "a config file's path (benchmarks/configs/quickstart.json: 15 minutes)");

  experiment::TrainRunOptions options;
  options.resume = resume;
  options.sitting_minutes = minutes;
  std::optional<py::error_already_set> failed;
  if (!callback.is_none()) {
    options.on_evaluation = [&](const nlohmann::json& eval) {
      py::gil_scoped_acquire locked;
      if (failed) return true;
      try {
        const py::object answer = callback(from_json(eval));
        if (answer.is_none()) return true;
        const int truth = PyObject_IsTrue(answer.ptr());  // a NumPy array of two raises
        if (truth < 0) throw py::error_already_set();
        return truth == 1;
      } catch (py::error_already_set& e) {
        // The run stops as after Ctrl-C (a checkpoint, no final.json: it is not finished), then
        // the exception is raised again.
        failed = std::move(e);
        algos::stop_requested().store(true);
        return true;
      }
    };
  }
  experiment::TrainRunResult result;
  {
    const StopSignals stopping;
    py::gil_scoped_release unlocked;
    result = experiment::train_run(std::move(c), run_dir, options);
  }
  const bool interrupted = algos::stop_requested().exchange(false) && !result.finished;
  if (failed) throw std::move(*failed);
  if (interrupted && stop_signal == SIGINT) {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
  }
  if (interrupted && stop_signal != 0) {
    // SIGTERM or SIGHUP, once checkpointed: what the process would have done without us (by
    // default, end; a Python handler runs now).
    std::raise(stop_signal);
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
  }
  py::dict out;
  out["exit_code"] = result.exit_code;
  out["finished"] = result.finished;
  out["env_steps"] = result.env_steps;
  out["evaluation"] =
      from_json(result.evaluation.is_null() ? nlohmann::json::object() : result.evaluation);
  return out;
}

}  // namespace

PYBIND11_MODULE(_itorl, m) {
  m.doc() = "itorl: imitator learning (DAAC) in C++, from Python";
  experiment::wire_services();
  py::register_exception<core::Error>(m, "Error", PyExc_RuntimeError);

  m.def("suites", &envs::suite_names, "Every registered suite's name.");

  m.def(
      "make",
      [](const std::string& name, const std::string& preset, uint64_t seed,
         std::optional<std::string> demos, std::optional<std::string> render_mode, int render_width,
         py::kwargs options) {
        return std::make_unique<Env>(make_made(name, preset, seed, demos, options),
                                     std::move(render_mode), render_width);
      },
      py::arg("name"), py::arg("preset") = "", py::arg("seed") = 0, py::arg("demos") = py::none(),
      py::arg("render_mode") = py::none(), py::arg("render_width") = 480,
      "An env of suite `name` with Gymnasium's API; its tasks are the demos of the suite made "
      "from `seed` at `preset` (or of the demo file `demos`). Other keywords set config keys: "
      "view_length=2 (the domain's section), suite={'train_demos_per_map': 5}, "
      "**{'eval.start_offset': 0}.");
  m.def(
      "make_vec",
      [](const std::string& name, int num_envs, int threads, const std::string& preset,
         uint64_t seed, std::optional<std::string> demos, py::kwargs options) {
        return std::make_unique<VecEnv>(make_made(name, preset, seed, demos, options), num_envs,
                                        threads);
      },
      py::arg("name"), py::arg("num_envs"), py::arg("threads") = 1, py::arg("preset") = "",
      py::arg("seed") = 0, py::arg("demos") = py::none(),
      "`num_envs` envs of suite `name` stepped together on `threads` C++ threads (env i seeded "
      "seed + i), auto-resetting on the step after an episode ends (Gymnasium's next-step mode).");

  py::class_<Env>(m, "Env", "One env of a suite, with Gymnasium's API (itorl.make).")
      .def("reset", &Env::reset, py::kw_only(), py::arg("seed") = py::none(),
           py::arg("options") = py::none(),
           "Starts an episode on a demo's task: options split ('train'/'seen', 'new_demo', "
           "'new_map'), demo (its place in the split; drawn if absent), start_step, start_noise. "
           "Returns (observation, info).")
      .def("step", &Env::step, py::arg("action"),
           "Returns (observation, reward, terminated, truncated, info).")
      .def("render", &Env::render, "The current state as an RGB array (height, width, 3).")
      .def("close", [](Env&) {})
      .def("__enter__", [](py::object self) { return self; })
      .def("__exit__", [](Env&, py::args) { return false; })
      .def("_step_many", &Env::step_many, py::arg("actions"))
      .def_property_readonly("demo", &Env::demo, "The current episode's demo, as a dict.")
      .def_property_readonly("demos", &Env::demos, "The whole demo set, as itorl.read_demos.")
      .def_property_readonly("config", &Env::config, "The resolved config the env was made with.")
      .def_property_readonly("suite", &Env::suite)
      .def_property_readonly("failure", &Env::failure, "The suite's word for a failed episode.")
      .def_property_readonly("feature_names", &Env::feature_names)
      .def_property_readonly("observation_space", &Env::observation_space)
      .def_property_readonly("action_space", &Env::action_space)
      .def_property_readonly("render_mode", &Env::render_mode)
      .def_property_readonly("unwrapped", [](py::object self) { return self; })
      .def_property_readonly_static("metadata", [](py::object) {
        py::dict d;
        d["render_modes"] = py::make_tuple("rgb_array");
        return d;
      });

  py::class_<VecEnv>(m, "VecEnv", "N envs stepped on C++ threads (itorl.make_vec).")
      .def("reset", &VecEnv::reset, py::kw_only(), py::arg("seed") = py::none(),
           py::arg("options") = py::none(),
           "Resets every env (env i seeded seed + i); options as Env.reset's, with demo a "
           "list of one place per env. Returns (observations (N, S), info).")
      .def("step", &VecEnv::step, py::arg("actions"),
           "Returns (observations, rewards, terminated, truncated, info), each with N rows; "
           "info['reset'] marks the envs this step reset.")
      .def("demo", &VecEnv::demo, py::arg("i"), "Env i's current demo, as a dict.")
      .def("outcome", &VecEnv::outcome, py::arg("i"),
           "How env i's last episode ended ('success', the failure word, 'time_limit', "
           "'ended'), until its next reset; '' while it runs.")
      .def("close", [](VecEnv&) {})
      .def("__enter__", [](py::object self) { return self; })
      .def("__exit__", [](VecEnv&, py::args) { return false; })
      .def("_step_many", &VecEnv::step_many, py::arg("actions"))
      .def_property_readonly("num_envs", &VecEnv::num_envs)
      .def_property_readonly("config", &VecEnv::config)
      .def_property_readonly("suite", &VecEnv::suite)
      .def_readonly("single_observation_space", &VecEnv::single_observation_space_)
      .def_readonly("single_action_space", &VecEnv::single_action_space_)
      .def_readonly("observation_space", &VecEnv::observation_space_)
      .def_readonly("action_space", &VecEnv::action_space_);

  m.def(
      "read_demos",
      [](const std::string& path) {
        core::DemoSet set;
        {
          py::gil_scoped_release unlocked;
          set = core::read_demo_file(path);
        }
        return demo_set_dict(set);
      },
      py::arg("path"),
      "A demo file as {'spec': {...}, 'train': [demo, ...], 'new_demo': [...], ...}; each demo a "
      "dict of NumPy arrays (observations (T+1, S), actions (T, A), features (T+1, F), rewards, "
      "terminations, truncations (T), task_param (W), env_states) and its task.");
  m.def(
      "write_demos",
      [](const std::string& path, const py::dict& spec, py::handle demos) {
        const core::DemoSet set = demo_set_from(path, spec, demos);
        py::gil_scoped_release unlocked;
        core::write_demo_file(path, set);
      },
      py::arg("path"), py::arg("spec"), py::arg("demos"),
      "Writes a demo file from `spec` and `demos` (read_demos' dict of splits, or a list of demo "
      "dicts each naming its split), checked as itorl checks every demo file.");

  py::class_<Imitator>(m, "Imitator", "A trained imitator: a run folder or an exported policy.")
      .def(py::init([](const std::string& folder, int threads) {
             py::gil_scoped_release unlocked;
             return std::make_unique<Imitator>(folder, ImitatorOptions{threads});
           }),
           py::arg("folder"), py::arg("threads") = 1)
      .def(
          "reset",
          [](Imitator& self, py::handle demo) {
            if (py::isinstance<py::list>(demo) || py::isinstance<py::tuple>(demo)) {
              std::vector<core::Demo> demos;
              int k = 0;
              for (const auto d : demo)
                demos.push_back(demo_from(d, "demos[" + std::to_string(k++) + "]"));
              py::gil_scoped_release unlocked;
              self.set_demos(demos);
            } else {
              const core::Demo d = demo_from(demo, "demo");
              py::gil_scoped_release unlocked;
              self.set_demo(d);
            }
          },
          py::arg("demo"),
          "The demo to follow (a dict), or one demo per row of act()'s batch (a list).")
      .def(
          "act",
          [](Imitator& self, py::handle observation, bool sample) -> py::object {
            const auto a = FloatArray::ensure(observation);
            if (a && a.ndim() == 1) {
              const core::MatrixRF o =
                  matrix(observation, "observation", self.observation_dim(), true);
              Eigen::VectorXf out;
              {
                py::gil_scoped_release unlocked;
                out = self.act(Eigen::Map<const Eigen::VectorXf>(o.data(), o.cols()), sample);
              }
              return vector(out);
            }
            const core::MatrixRF o = matrix(observation, "observation", self.observation_dim());
            core::MatrixRF out;
            {
              py::gil_scoped_release unlocked;
              out = self.act_batch(o, sample);
            }
            return array(out);
          },
          py::arg("observation"), py::arg("sample") = false,
          "The action (A,) for an observation (S,), or actions (N, A) for observations (N, S).")
      .def_property_readonly("observation_dim", &Imitator::observation_dim)
      .def_property_readonly("action_dim", &Imitator::action_dim)
      .def_property_readonly("suite", &Imitator::suite)
      .def_property_readonly("env_steps", &Imitator::env_steps)
      .def_property_readonly("action_low", &Imitator::action_low)
      .def_property_readonly("action_high", &Imitator::action_high);

  // For the tests: the actions of the actor inside itorl (algos::DemoPolicy, as the evaluation
  // acts), for comparing itorl.Imitator with it on the same inputs.
  m.def("_actor_actions", [](const std::string& folder, py::handle demo, py::handle observations) {
    const core::Demo d = demo_from(demo, "demo");
    const core::MatrixRF obs = matrix(observations, "observations", d.observations.cols());
    core::MatrixRF a;
    {
      py::gil_scoped_release unlocked;
      algos::LoadedPolicy policy = algos::load_policy(folder);
      const auto spec = envs::make_suite(policy.config)->spec();
      algos::DemoPolicy acting(*policy.actor, algos::policy_bounds(spec, policy.config));
      acting.set_demos(std::vector<const core::Demo*>(static_cast<size_t>(obs.rows()), &d));
      a = acting.act(obs, true);
    }
    return array(a);
  });

  m.def("train", &train, py::arg("config"), py::arg("run_dir"), py::arg("callback") = py::none(),
        py::arg("minutes") = py::none(), py::arg("resume") = false,
        "Trains a run in `run_dir` through the run layer (as `itorl train`): `config` a dict of "
        "keys ({'suite.name': ..., 'suite.preset': 'tiny'} or nested sections), a JSON file's "
        "path, or None with resume=True. `callback(evaluation)` sees each evaluation; False "
        "ends the run there. Ctrl-C checkpoints, then raises KeyboardInterrupt. Returns "
        "{'finished', 'env_steps', 'evaluation', 'exit_code'}.");
}
