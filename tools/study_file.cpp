#include "tools/study_file.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <set>

#include "algos/methods.h"
#include "core/atomic_file.h"
#include "core/config.h"
#include "core/error.h"
#include "core/json_text.h"
#include "core/metrics.h"
#include "envs/registry.h"
#include "experiment/config_schema.h"
#include "experiment/plugins.h"

namespace itorl::tools {
using namespace experiment;  // the run layer, which the command line parses and prints around
namespace fs = std::filesystem;

namespace {

template <class T>
T field(const nlohmann::json& j, const std::string& file, const char* key, T fallback) {
  if (!j.contains(key)) return fallback;
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw core::Error(file, key, std::string("wrong type: ") + e.what());
  }
}

}  // namespace

std::string task_dir(const std::string& task) {
  std::string s = task;
  std::replace(s.begin(), s.end(), '/', '_');
  return s;
}

namespace {

// "a+b" → {"a", "b"} (split at every `sep`, empty parts kept).
std::vector<std::string> split_on(const std::string& text, char sep) {
  std::vector<std::string> parts;
  for (size_t begin = 0;;) {
    const size_t end = text.find(sep, begin);
    parts.push_back(text.substr(begin, end == std::string::npos ? end : end - begin));
    if (end == std::string::npos) return parts;
    begin = end + 1;
  }
}

// "a.b.c" → {"a", "b", "c"}; an Error naming the sweep key unless every part is non-empty.
std::vector<std::string> dotted(const std::string& key, const std::string& file,
                                const std::string& where) {
  std::vector<std::string> parts = split_on(key, '.');
  for (const auto& p : parts)
    if (p.empty()) throw core::Error(file, where, "'" + key + "' is not a config key (a.b.c)");
  return parts;
}

// A value as it reads in a row's name: numbers and booleans as JSON writes them, strings bare.
std::string label_of(const nlohmann::json& v) {
  return v.is_string() ? v.get<std::string>() : v.dump();
}

// The sweep's rows become variants: each listed method (or variant) at each combination of the
// swept values, in the order methods × combinations (the product over keys, the last fastest).
void expand_sweep(Study& s, const std::string& file) {
  if (!s.sweep.is_object())
    throw core::Error(file, "sweep", "expected an object: config key → a list of values");
  if (s.sweep.empty()) return;
  struct Key {
    std::string name;
    std::vector<std::vector<std::string>> paths;  // the config keys it sets
    std::vector<nlohmann::json> values;
  };
  std::vector<Key> keys;
  for (const auto& [name, values] : s.sweep.items()) {
    const std::string where = "sweep." + name;
    Key k{name, {}, {}};
    for (const std::string& one : split_on(name, '+')) {
      if (one == "method" || one == "seed" || one == "suite.name")
        throw core::Error(file, where,
                          "'" + one + "' is set by the study for each run (methods, seeds, tasks)");
      k.paths.push_back(dotted(one, file, where));
    }
    if (!values.is_array() || values.empty())
      throw core::Error(file, where, "expected a non-empty list of values");
    for (const auto& v : values) {
      if (!v.is_primitive() || v.is_null())
        throw core::Error(file, where, "expected numbers, strings or booleans, got " + v.dump());
      if (std::find(k.values.begin(), k.values.end(), v) != k.values.end())
        throw core::Error(file, where,
                          "lists " + v.dump() + " twice (two runs would share a folder)");
      k.values.push_back(v);
    }
    keys.push_back(std::move(k));
  }
  std::vector<std::string> rows;
  for (const std::string& m : s.methods) {
    const bool variant = s.variants.contains(m);
    std::vector<size_t> at(keys.size(), 0);  // one combination, an index per key
    for (;;) {
      nlohmann::json v = variant ? s.variants[m] : nlohmann::json{{"method", m}};
      std::string name = m + "@";
      Study::SweepPoint point{m, {}};
      for (size_t i = 0; i < keys.size(); ++i) {
        const nlohmann::json& value = keys[i].values[at[i]];
        for (const auto& path : keys[i].paths) {
          nlohmann::json* node = &v;
          for (size_t p = 0; p + 1 < path.size(); ++p) {
            if (!node->contains(path[p])) (*node)[path[p]] = nlohmann::json::object();
            node = &(*node)[path[p]];
            if (!node->is_object())
              throw core::Error(
                  file, "sweep." + keys[i].name,
                  "'" + path[p] + "' is a value, not a section, in " + m + "'s config");
          }
          (*node)[path.back()] = value;
        }
        name += (i ? "," : "") + keys[i].name + "=" + label_of(value);
        point.values.push_back(value);
      }
      if (name.find('/') != std::string::npos)
        throw core::Error(file, "sweep", "the row " + name + " would name a folder with '/'");
      s.variants[name] = v;
      s.swept[name] = point;
      rows.push_back(name);
      size_t i = keys.size();  // the next combination: the last key fastest
      while (i > 0 && ++at[i - 1] == keys[i - 1].values.size()) at[--i] = 0;
      if (i == 0) break;
    }
  }
  s.methods = rows;
}

}  // namespace

Study read_study(const std::string& file) {
  const nlohmann::json j = core::read_json_file(file);
  if (!j.is_object()) throw core::Error(file, "", "expected a JSON object");
  static const std::set<std::string> known = {
      "name",     "out",         "methods",       "tasks",    "seeds",
      "config",   "task_config", "method_config", "variants", "sweep",
      "parallel", "description", "keep_policy"};
  for (const auto& [key, value] : j.items())
    if (!known.count(key))
      throw core::Error(file, key,
                        "unknown key (known: name, description, out, methods, tasks, seeds, "
                        "config, task_config, method_config, variants, sweep, parallel, "
                        "keep_policy)");
  if (j.contains("keep_policy") && !j["keep_policy"].is_boolean())
    throw core::Error(file, "keep_policy",
                      "expected true or false, got " + j["keep_policy"].dump());
  Study s;
  s.name = field<std::string>(j, file, "name", fs::path(file).stem().string());
  s.out = field<std::string>(j, file, "out", "runs/suites/" + s.name);
  s.methods = field<std::vector<std::string>>(j, file, "methods", {});
  s.tasks = field<std::vector<std::string>>(j, file, "tasks", {});
  // Integers as written: nlohmann would turn -1 into 2^64 - 1 and 1.5 into 1.
  if (j.contains("seeds")) {
    if (!j["seeds"].is_array()) throw core::Error(file, "seeds", "expected a list of seeds");
    for (const auto& v : j["seeds"])
      if (!v.is_number_unsigned())
        throw core::Error(file, "seeds", "expected non-negative integers, got " + v.dump());
  }
  if (j.contains("parallel") &&
      (!j["parallel"].is_number_integer() || j["parallel"].get<int64_t>() < 1 ||
       j["parallel"].get<int64_t>() > 256))
    throw core::Error(file, "parallel",
                      "expected an integer from 1 to 256, got " + j["parallel"].dump());
  s.seeds = field<std::vector<uint64_t>>(j, file, "seeds", {});
  s.config = field<nlohmann::json>(j, file, "config", nlohmann::json::object());
  s.task_config = field<nlohmann::json>(j, file, "task_config", nlohmann::json::object());
  s.method_config = field<nlohmann::json>(j, file, "method_config", nlohmann::json::object());
  s.variants = field<nlohmann::json>(j, file, "variants", nlohmann::json::object());
  s.parallel = field<int>(j, file, "parallel", 1);
  s.keep_policy = field<bool>(j, file, "keep_policy", false);
  if (s.methods.empty()) throw core::Error(file, "methods", "needs at least one method");
  if (s.tasks.empty()) throw core::Error(file, "tasks", "needs at least one task");
  if (s.seeds.empty()) throw core::Error(file, "seeds", "needs at least one seed");
  if (!s.config.is_object()) throw core::Error(file, "config", "expected an object");
  if (!s.task_config.is_object())
    throw core::Error(file, "task_config", "expected an object: task → config overrides");
  for (const auto& [t, overrides] : s.task_config.items())
    if (std::find(s.tasks.begin(), s.tasks.end(), t) == s.tasks.end() || !overrides.is_object())
      throw core::Error(file, "task_config." + t,
                        "expected an object of config overrides for one of the study's tasks");
  if (!s.method_config.is_object())
    throw core::Error(file, "method_config", "expected an object: method → config overrides");
  if (!s.variants.is_object())
    throw core::Error(file, "variants",
                      "expected an object: name → {\"method\": a method, config overrides}");
  for (auto& [name, v] : s.variants.items()) {
    const std::string where = "variants." + name;
    if (!v.is_object() || !v.contains("method") || !v["method"].is_string())
      throw core::Error(file, where,
                        "expected an object naming its \"method\", with config overrides");
    try {
      algos::method(v["method"].get<std::string>());
    } catch (const core::Error& e) {
      throw core::Error(file, where + ".method", e.message());
    }
    const auto& all = algos::methods();
    const std::string variant = name;  // a structured binding cannot be captured (C++17)
    const bool registered = std::any_of(all.begin(), all.end(),
                                        [&](const algos::Method& m) { return m.name == variant; });
    if (registered)
      throw core::Error(file, where,
                        "is a method's name: give the variant its own (its runs' folder and row)");
    // As method_config for an unlisted method: a variant nobody runs is a mistake, not a no-op.
    if (std::find(s.methods.begin(), s.methods.end(), name) == s.methods.end())
      throw core::Error(file, where, "is not listed in `methods`: list it to run it, or remove it");
  }
  for (const auto& m : s.methods) try {
      if (!s.variants.contains(m)) algos::method(m);
    } catch (const core::Error& e) {
      throw core::Error(file, "methods", e.message() + " (nor one of the file's variants)");
    }
  // The registered methods the runs use: the listed ones and the variants' own.
  std::set<std::string> bases;
  for (const auto& m : s.methods)
    bases.insert(s.variants.contains(m) ? s.variants[m]["method"].get<std::string>() : m);
  auto unique = [&](const auto& list, const char* key) {
    for (size_t a = 0; a < list.size(); ++a)
      for (size_t b = a + 1; b < list.size(); ++b)
        if (list[a] == list[b])
          throw core::Error(file, key,
                            "lists the same entry twice (two runs would share a folder)");
  };
  unique(s.methods, "methods");
  unique(s.tasks, "tasks");
  unique(s.seeds, "seeds");
  for (const auto& [m, overrides] : s.method_config.items())
    if (!bases.count(m) || !overrides.is_object())
      throw core::Error(file, "method_config." + m,
                        "expected an object of config overrides for one of the suite's methods");
  // What the suite sets per run cannot also be set by its config; plugin and demo file paths
  // are the suite file's (each run's config is written into the run's own folder).
  const fs::path base = fs::absolute(file).parent_path();
  auto check_run_config = [&](nlohmann::json& c, const std::string& where) {
    static const std::pair<const char*, const char*> per_run[] = {{"method", "methods"},
                                                                  {"seed", "seeds"}};
    for (const auto& [key, by] : per_run)
      if (c.contains(key))
        throw core::Error(file, where + "." + key,
                          std::string("set by the suite for each run: list it in `") + by + "`");
    if (c.contains("suite")) {
      if (!c["suite"].is_object()) throw core::Error(file, where + ".suite", "expected an object");
      if (c["suite"].contains("name"))
        throw core::Error(file, where + ".suite.name",
                          "set by the suite for each run: list it in `tasks`");
    }
    if (c.contains("plugins") && c["plugins"].is_array())
      for (auto& p : c["plugins"])
        if (p.is_string() && fs::path(p.get<std::string>()).is_relative())
          p = (base / p.get<std::string>()).lexically_normal().string();
    if (c.contains("demos") && c["demos"].is_string() && !c["demos"].get<std::string>().empty() &&
        fs::path(c["demos"].get<std::string>()).is_relative())
      c["demos"] = (base / c["demos"].get<std::string>()).lexically_normal().string();
  };
  check_run_config(s.config, "config");
  for (auto it = s.task_config.begin(); it != s.task_config.end(); ++it)
    check_run_config(it.value(), "task_config." + it.key());
  for (auto it = s.method_config.begin(); it != s.method_config.end(); ++it)
    check_run_config(it.value(), "method_config." + it.key());
  for (auto it = s.variants.begin(); it != s.variants.end(); ++it) {
    nlohmann::json overrides = it.value();
    overrides.erase("method");  // a variant names its method; the rest is per-run config
    check_run_config(overrides, "variants." + it.key());
    overrides["method"] = it.value()["method"];
    it.value() = overrides;  // plugin paths made absolute
  }
  // A task may be a plugin's domain: the study's plugins load before the tasks are checked.
  auto load_plugins = [&](const nlohmann::json& c, const std::string& where) {
    if (!c.contains("plugins") || !c["plugins"].is_array()) return;
    for (const auto& p : c["plugins"]) try {
        if (p.is_string()) load_plugin(p.get<std::string>());
      } catch (const core::Error& e) {
        throw core::Error(file, where + ".plugins", e.what());
      }
  };
  load_plugins(s.config, "config");
  for (auto it = s.task_config.begin(); it != s.task_config.end(); ++it)
    load_plugins(it.value(), "task_config." + it.key());
  for (auto it = s.method_config.begin(); it != s.method_config.end(); ++it)
    load_plugins(it.value(), "method_config." + it.key());
  for (auto it = s.variants.begin(); it != s.variants.end(); ++it)
    load_plugins(it.value(), "variants." + it.key());
  for (const auto& t : s.tasks) try {
      envs::SuiteRegistry::global().domain_of(t);
    } catch (const core::Error& e) {
      throw core::Error(file, "tasks", e.message());
    }
  s.sweep = field<nlohmann::json>(j, file, "sweep", nlohmann::json::object());
  expand_sweep(s, file);
  return s;
}

std::vector<StudyRun> expand(const Study& s, const std::string& file) {
  std::vector<StudyRun> runs;
  for (const auto& task : s.tasks)
    for (const auto& method : s.methods)
      for (uint64_t seed : s.seeds) {
        StudyRun r;
        r.method = method;
        r.task = task;
        r.seed = seed;
        r.dir = s.out + "/" + task_dir(task) + "/" + method + "/seed" + std::to_string(seed);
        const bool variant = s.variants.contains(method);
        const std::string base = variant ? s.variants[method]["method"].get<std::string>() : method;
        r.config = s.config;
        if (s.task_config.contains(task)) r.config.merge_patch(s.task_config[task]);
        if (s.method_config.contains(base)) r.config.merge_patch(s.method_config[base]);
        if (variant) r.config.merge_patch(s.variants[method]);
        r.config["method"] = base;
        r.config["seed"] = seed;
        r.config["suite"]["name"] = task;
        runs.push_back(std::move(r));
      }
  // Every run's config must load, and its networks build, before any run starts (a typo fails
  // now, not in an hour). The scratch file is this process's own, outside the output folder
  // (`--list` writes nothing there), and removed however the check ends.
  const std::string tmp =
      (fs::temp_directory_path() / ("itorl-suite-check-" + std::to_string(getpid()) + ".json"))
          .string();
  struct Cleanup {
    const std::string& path;
    ~Cleanup() {
      std::error_code ignored;
      fs::remove(path, ignored);
    }
  } cleanup{tmp};
  std::set<std::string> built;  // method|task pairs whose networks were built
  for (auto& r : runs) {
    core::write_file_atomic(tmp, r.config.dump(2) + "\n");
    try {
      const core::Config config = load_config(tmp, {});
      r.resolved = config.values();
      // The networks, once per method and task (seeds do not change them): a demo file's
      // dimensions are known only once it is read, when the run starts.
      if (built.insert(r.method + "|" + r.task).second) check_config(config);
    } catch (const core::Error& e) {
      // The error's own file (a plugin, a demo file) matters; the scratch file does not.
      const std::string what =
          e.file().empty() || e.file() == tmp ? e.message() : e.file() + ": " + e.message();
      throw core::Error(file, e.field(), "run " + r.dir + ": " + what);
    }
  }
  return runs;
}

RunState run_state(const StudyRun& r) {
  if (fs::exists(r.dir + "/final.json")) return RunState::kDone;
  if (fs::exists(r.dir + "/checkpoints/latest.pt")) return RunState::kResume;
  return RunState::kNew;
}

namespace {
// The keys under `at` whose values differ between run and now, over the keys both have (a key
// since removed is not a difference the run can act on).
void differing(const nlohmann::json& run, const nlohmann::json& now, const std::string& at,
               std::vector<std::string>& out) {
  if (run.is_object() && now.is_object()) {
    for (const auto& [key, value] : run.items())
      if (now.contains(key)) differing(value, now[key], at.empty() ? key : at + "." + key, out);
  } else if (run != now) {
    out.push_back(at + ": " + run.dump() + " in the run, " + now.dump() + " now");
  }
}

// A started run's config.json as `itorl train --resume` reads it: a key it predates takes its
// default, which is how it ran. A key since removed or a range since narrowed (renamed keys load):
// what the file has, as it is (the run reports its own problem when it resumes). Discarded JSON
// when the file is missing or not JSON.
nlohmann::json run_config_values(const StudyRun& r) {
  const std::string file = r.dir + "/config.json";
  if (!fs::exists(file)) return nlohmann::json(nlohmann::json::value_t::discarded);
  try {
    return load_run_config(file, {}).values();
  } catch (const core::Error&) {
    return core::parse_json_or_discarded(core::read_file(file));
  }
}
}  // namespace

std::vector<std::string> stale(const StudyRun& r) {
  std::vector<std::string> out;
  const nlohmann::json run = run_config_values(r);
  if (!run.is_discarded()) differing(run, r.resolved, "", out);
  return out;
}

std::optional<LoggedRow> last_logged(const std::string& run_dir) {
  const std::string file = run_dir + "/metrics.csv";
  if (!fs::exists(file)) return std::nullopt;
  const core::MetricsTable m = core::read_metrics_csv(file);
  if (m.rows.empty()) return std::nullopt;
  return LoggedRow{m.column("env_steps").back(), m.column("updates").back(),
                   m.column("elapsed_s").back() / 60};
}

std::string logged_progress(const StudyRun& r) {
  std::optional<LoggedRow> row;
  try {
    row = last_logged(r.dir);
  } catch (const core::Error&) {
  }
  if (!row) return "";
  // The run keeps the budget it started with (stale() says when the study's differs).
  const nlohmann::json run = run_config_values(r);
  const nlohmann::json train = run.is_object() && run.contains("train") && run["train"].is_object()
                                   ? run["train"]
                                   : r.resolved.value("train", nlohmann::json::object());
  auto number = [&](const char* key) {  // a raw config.json may hold anything
    return train.contains(key) && train[key].is_number() ? train[key].get<double>() : 0.0;
  };
  const double budget_minutes = number("max_minutes");
  char out[160];
  std::snprintf(out, sizeof out, "logged %.0f of %.0f env steps, %.1f", row->env_steps,
                number("env_steps"), row->minutes);
  char budget[48] = " min";
  if (budget_minutes > 0) std::snprintf(budget, sizeof budget, " of %g min", budget_minutes);
  return std::string(out) + budget;
}

}  // namespace itorl::tools
