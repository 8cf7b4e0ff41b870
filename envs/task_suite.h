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

#include "core/canvas.h"

namespace itorl::core {
class Progress;
}

namespace itorl::envs {

/// Which suite, and how many maps and demos it has (config section "suite"). The defaults are
/// the smallest valid sizes and no suite: a domain's presets give each of its suites its sizes
/// (the built-in domains: paper, small and tiny), and the run layer's default config names the
/// suite a config without one trains (experiment/config_schema.h). What a "map" is belongs to
/// the domain (the maze: a layout; a table scene; one world).
struct SuiteOptions {
  std::string name;             ///< a registered suite (envs::suite_names()); must be set
  std::string preset;           ///< one of its domain's presets; "": the domain's first
  int maps = 1;                 ///< training maps
  int train_demos_per_map = 1;  ///< demos per training map in the train split
  int new_demos_per_map = 0;    ///< further demos per training map, held out (new_demo)
  int new_maps = 0;             ///< maps never trained on (new_map)
  int new_map_demos = 0;        ///< demos per new map

  /// The valid interval of each numeric field (core::Config::set_ranges' form: "[lo, hi]",
  /// "(lo, hi]"), beside its default: what the config accepts for this section.
  static nlohmann::json ranges() {
    return {{"maps", "[1, 1e6]"},
            {"train_demos_per_map", "[1, 1e7]"},
            {"new_demos_per_map", "[0, 1e7]"},
            {"new_maps", "[0, 1e6]"},
            {"new_map_demos", "[0, 1e7]"}};
  }
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SuiteOptions, name, preset, maps,
                                                train_demos_per_map, new_demos_per_map, new_maps,
                                                new_map_demos)

/// Checks a name is set and the sizes (maps >= 1, counts >= 0); an Error names the key
/// ("suite.maps").
void validate(const SuiteOptions& suite);

/// The spec a suite's demo file records: its name, env options and the EnvSpec's dimensions.
core::DemoSetSpec demo_set_spec(const std::string& suite, const EnvSpec& spec,
                                const nlohmann::json& env_options);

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
  /// The world box of this suite's pictures: draw() draws inside it (a 3-D domain lays a top and
  /// a side view side by side in it). Pictures keep its aspect.
  virtual core::Box picture_world() const = 0;
  /// Draws `demo` onto `canvas`, with `env` (made by make_env(), in an episode of the demo's
  /// task) in its current state, an agent's `path` (one row of features per step: env.features();
  /// none drawn below two rows) and a `title`. The canvas spans picture_world().
  virtual void draw(core::Canvas& canvas, const Env& env, const core::Demo& demo,
                    const core::MatrixRF& path, const std::string& title) const = 0;
};

}  // namespace itorl::envs
