#pragma once
// The study file of `itorl suite`: a comparison study of methods × task suites × seeds (JSON,
// benchmarks/studies/*.json), read and checked, expanded into its runs, and each run's state on
// disk. ("Study" here, since a "suite" is also one benchmark task: envs::TaskSuite.)

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace itorl::tools {

/// A study file, read and checked.
struct Study {
  std::string name, out;
  std::vector<std::string> methods, tasks;  ///< tasks: registered suite names
  std::vector<uint64_t> seeds;
  nlohmann::json config = nlohmann::json::object();         ///< every run
  /// task → overrides, over `config` and under the method's: a task's own sizes (240 maps on
  /// one task, 12 on another) in one study.
  nlohmann::json task_config = nlohmann::json::object();
  nlohmann::json method_config = nlohmann::json::object();  ///< method → overrides
  /// Named variants of a method, listed in `methods` like methods: name → {"method": a
  /// registered method, ...config overrides}. A variant's runs get the study's config, its
  /// method's method_config, then its own overrides (one factor changed from a baseline).
  nlohmann::json variants = nlohmann::json::object();
  /// Config keys varied across runs: key → values; a key may name several config keys joined
  /// by "+" (each set to the value: "actor.embed+critic.embed"). Every listed method runs at
  /// every combination (the product over keys) as a row of its own, named
  /// "<method>@<key>=<value>[,<key>=<value>...]" (read_study adds these rows to `methods` and
  /// `variants`, so the runs and the tables need nothing more).
  nlohmann::json sweep = nlohmann::json::object();
  /// The sweep's rows: row name → {the method or variant it was made from, its values}.
  struct SweepPoint {
    std::string from;
    std::vector<nlohmann::json> values;  ///< in the order of sweep's keys
  };
  std::map<std::string, SweepPoint> swept;
  int parallel = 1;
  /// Each finished run's actor exported to <run>/policy (itorl export; 742 kB at dn_small_60's
  /// sizes): what a committed run keeps to be evaluated again (`itorl eval --run`) on a machine
  /// where its checkpoints and demos.h5 (not committed) are gone; its demos are made again from its
  /// config and checked against the digest the policy records.
  bool keep_policy = false;
};

/// One run of a study: a method (or a variant's name) on a task with a seed, in its own folder.
struct StudyRun {
  std::string method, task, dir;  ///< method: the row of the study's tables and the folder
  uint64_t seed = 0;
  nlohmann::json config;  ///< what the study gives it (written as suite_config.json)
  /// config as `itorl train` resolves it: the method's and the domain's defaults, the suite's
  /// presets, then config (what a run started now writes to its config.json). Set by expand().
  nlohmann::json resolved;
};

/// Reads and checks a study file; loads the plugins its config names (a task may be a plugin's
/// domain). Errors name the file and the key.
Study read_study(const std::string& file);
/// Every run of the study, each run's config loaded and its networks built once per method and
/// task before any run starts (errors name the file and the run).
std::vector<StudyRun> expand(const Study& s, const std::string& file);

enum class RunState { kDone, kResume, kNew };
/// kDone: final.json exists; kResume: a checkpoint; kNew: neither.
RunState run_state(const StudyRun& r);
/// How a started run's config differs from what the study now gives it, one line per key
/// ("suite.maps: 12 in the run, 48 now"); empty when it does not. Compared is the run's own
/// config.json, read as `itorl train --resume` reads it (a key it predates takes its default),
/// against r.resolved, key by key: so an edited study file and a changed preset are noticed, a
/// key added since is noticed only if the study now sets it to other than its default, and a
/// run copied from another study with the same resolved config is not stale.
std::vector<std::string> stale(const StudyRun& r);
/// A run's last metrics.csv row (its last evaluation): env steps, updates, training minutes
/// (all its sittings). nullopt when the run has none yet; an Error when the file is unreadable.
struct LoggedRow {
  double env_steps = 0, updates = 0, minutes = 0;
};
std::optional<LoggedRow> last_logged(const std::string& run_dir);
/// How far a started run got by last_logged(), against its own budget (its config.json's
/// train.env_steps and, when set, train.max_minutes, which counts all its sittings): "logged
/// 421072 of 2000000 env steps, 43.2 of 180 min". That row is the run's last evaluation: a run
/// stopped cleanly resumes from its stop, up to train.eval_every env steps after it; one that
/// crashed from its last checkpoint, up to train.checkpoint_every before it. Empty when the run
/// has logged nothing or its metrics.csv cannot be read (the run says why when it resumes).
std::string logged_progress(const StudyRun& r);
/// The folder name of a task: "maze/single/obs/coord" → "maze_single_obs_coord".
std::string task_dir(const std::string& task);

}  // namespace itorl::tools
