#pragma once
// envs::TaskSuite: one named benchmark task of the paper (e.g. "maze/multi/obs/coord"). It builds
// the maps and tasks, runs the expert on each, and splits the demos into train, new_demo and
// new_map.

#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/demo.h"
#include "envs/env.h"

namespace itorl::core {
class Progress;
}

namespace itorl::envs {

/// How many maps and demos a suite has (config section "suite"). The defaults are the paper's
/// single-map sizes; suite_preset() gives each suite's paper, small and tiny sizes.
struct SuiteOptions {
  std::string name = "maze/single/noobs/coord";  ///< one of suite_names()
  std::string preset = "paper";                  ///< "paper", "small" or "tiny"
  int maps = 1;                                  ///< training maps
  int train_demos_per_map = 261;                 ///< demos per training map in the train split
  int new_demos_per_map = 29;  ///< further demos per training map, held out (new_demo)
  int new_maps = 0;            ///< maps never trained on (new_map)
  int new_map_demos = 0;       ///< demos per new map
  double goal_offset = 0.5;    ///< goals: a cell centre + U(±goal_offset)² (keeps walls away)
  /// Goal cells at most this many passages from the start square (0: any cell). 20 keeps demos
  /// near 40 steps (2 per cell), as the paper's 50-step horizon and the reference's T = 40 imply.
  int max_goal_distance = 20;
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SuiteOptions, name, preset, maps, train_demos_per_map, new_demos_per_map, new_maps, new_map_demos, goal_offset, max_goal_distance)

/// A benchmark task. Immutable; thread-safe to share once built.
class TaskSuite {
 public:
  virtual ~TaskSuite() = default;
  /// Its name, e.g. "maze/single/obs/coord".
  virtual const std::string& name() const = 0;
  virtual const EnvSpec& spec() const = 0;
  /// The env options (recorded in demo files, so an env can be rebuilt from one).
  virtual nlohmann::json env_options() const = 0;
  /// A new env of this suite (one per thread).
  virtual std::unique_ptr<Env> make_env() const = 0;
  /// Generates every demo of every split from `seed` (same seed, same demos); reports on
  /// `progress` (may be null).
  virtual core::DemoSet generate(uint64_t seed, core::Progress* progress) const = 0;
};

/// The names of every suite, e.g. the 8 maze tasks maze/{single,multi}/{noobs,obs}/{coord,nocoord}.
const std::vector<std::string>& suite_names();
/// True if `name` is a suite.
bool is_suite(const std::string& name);
/// The config overlay of a suite and preset: its sizes (section "suite") and env settings that
/// depend on the task (section "maze", e.g. view_length 1.5 for noobs/coord). An Error naming
/// the valid names for an unknown suite or preset.
nlohmann::json suite_preset(const std::string& name, const std::string& preset);
/// Builds suite `suite.name` with env options `env` (the "maze" section) and sizes `suite`.
std::unique_ptr<TaskSuite> make_suite(const SuiteOptions& suite, const nlohmann::json& env);
/// Rebuilds the suite a demo file was made with (its suite name and recorded env options) and
/// checks that the file's dimensions are the suite's; Errors name `source` (the file).
std::unique_ptr<TaskSuite> make_suite(const core::DemoSetSpec& spec, const std::string& source);

}  // namespace itorl::envs
