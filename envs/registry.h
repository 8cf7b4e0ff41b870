#pragma once
// envs::SuiteRegistry: every task suite by name, as models::Registry holds every architecture and
// Gymnasium's registry every environment id. A domain (the maze, a table of objects, a robot arm)
// registers its suites with their presets, its config section and its defaults, and a factory;
// the command line, the config schema, the trainer and the study runner know suites only
// through this registry, so a new domain is a new folder (or a --plugin library), never an edit
// of the framework. No torch here.

#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/demo.h"
#include "envs/task_suite.h"

namespace itorl::envs {

/// One suite of a domain, as reports and listings show it.
struct SuiteEntry {
  std::string name;         ///< e.g. "maze/multi/obs/coord": unique over every domain
  std::string label;        ///< its short label in tables, e.g. "multi/obs/coord"
  std::string description;  ///< one line for `itorl demos --list`
  /// The evaluation splits it has, in report order: "seen" and "new_demo", and "new_map" for
  /// suites with held-out maps. A report has a column for each.
  std::vector<std::string> splits = {"seen", "new_demo"};
};

/// Everything the framework needs of a domain. Construct with the fields set; the registry
/// copies it.
struct Domain {
  std::string name;         ///< e.g. "maze": also the name of its config section
  std::string description;  ///< one line for `itorl info`
  std::vector<SuiteEntry> suites;
  /// suite.preset's values; the first is the default (the built-in domains: "paper"), the last
  /// the smallest (the conformance check's, if there is no "tiny").
  std::vector<std::string> presets = {"paper", "small", "tiny"};
  /// The config section's defaults: every key the section accepts (the config schema), so
  /// `--set maze.view_length=2` is checked and an unknown key names the nearest one.
  nlohmann::json defaults = nlohmann::json::object();
  /// The config overlay of a suite at a preset (both valid): "suite" sizes and settings of the
  /// domain's section that depend on the suite, e.g. {"suite": {"maps": 12}, "maze": {...}}.
  /// Applied under what the user set.
  std::function<nlohmann::json(const std::string& suite, const std::string& preset)> preset;
  /// Builds a suite from its sizes and the domain's section (the defaults merged with what the
  /// user set). Errors name the key ("maze.cells").
  std::function<std::unique_ptr<TaskSuite>(const SuiteOptions& suite,
                                           const nlohmann::json& section)>
      make;
  /// Rebuilds the suite a demo file was made with from the env options recorded in it. Unset:
  /// make() with the file's suite name, default sizes and the recorded options as the section.
  std::function<std::unique_ptr<TaskSuite>(const core::DemoSetSpec& spec)> from_demos;
  /// Keys that earlier versions wrote elsewhere (old dotted key, new dotted key), so the run
  /// folders they left still load: {"suite.goal_offset", "maze.goal_offset"}.
  std::vector<std::pair<std::string, std::string>> renamed_keys;
};

/// The preset overlay of a one-world robot suite (the manipulation and control domains): `train`
/// demos to train on and `held_out` new demos, one map, no new maps, R_Itor's ending reward
/// scaled by `alpha` (paper Table 4: 200 for the robot tasks), and the input normaliser's std
/// floor relative to the observation's own scale (normalize.relative).
nlohmann::json robot_task_preset(int train, int held_out, double alpha);

/// Suite name → domain. The global registry holds the built-in domains; not thread-safe while
/// being modified (registration happens at start-up and when a plugin loads).
class SuiteRegistry {
 public:
  /// The process-wide registry, with the built-in domains registered.
  static SuiteRegistry& global();

  /// Adds a domain; an Error if it lacks a name (an identifier: its config section), a suite,
  /// make() or preset(), if a suite's name does not begin with "<domain>/" or its splits are not
  /// "seen" then distinct held-out splits, or if a name is taken. A suite without a label gets
  /// its name.
  void add(Domain domain);
  /// The domains, in registration order. References stay valid while domains are added.
  const std::deque<Domain>& domains() const { return domains_; }
  /// The domain of suite `name`; an Error naming `suite.name` and listing the known suites (and
  /// any registration that failed).
  const Domain& domain_of(const std::string& suite) const;
  /// The entry of suite `name` (same Error).
  const SuiteEntry& suite(const std::string& name) const;
  /// True if `name` is a registered suite.
  bool has_suite(const std::string& name) const;
  /// Every suite name, domain by domain in registration order.
  std::vector<std::string> suite_names() const;

  /// Registration errors of static initialisers (exceptions must not escape them); plugin
  /// loading and unknown-suite errors report them.
  void report_error(const std::string& message) { errors_.push_back(message); }
  const std::vector<std::string>& errors() const { return errors_; }

 private:
  std::deque<Domain> domains_;
  std::vector<std::string> errors_;
};

/// Every registered suite name (SuiteRegistry::global().suite_names()).
std::vector<std::string> suite_names();
/// True if `name` is a registered suite.
bool is_suite(const std::string& name);
/// The config overlay of a suite at a preset (Domain::preset); an Error naming the valid names
/// for an unknown suite or preset.
nlohmann::json suite_preset(const std::string& name, const std::string& preset);
/// Builds suite `suite.name` with `section`, its domain's config section, merged over the
/// domain's defaults.
std::unique_ptr<TaskSuite> make_suite(const SuiteOptions& suite, const nlohmann::json& section);
/// Builds the suite a resolved configuration describes: its "suite" section and the suite's
/// domain section.
std::unique_ptr<TaskSuite> make_suite(const nlohmann::json& config);
/// Builds suite `name` at `preset` with its domain's defaults (the conformance check, tests).
std::unique_ptr<TaskSuite> make_preset_suite(const std::string& name, const std::string& preset);
/// The domain section a demo file's suite is rebuilt with: the domain's defaults, then the
/// file's env options over them, object by object (a key the file lacks, written before it
/// existed, has its default). A domain with `from_demos` rebuilds from the file alone: only
/// the file's options.
nlohmann::json rebuilt_env_options(const Domain& domain, const core::DemoSetSpec& spec);
/// Rebuilds the suite a demo file was made with (its suite name and recorded env options) and
/// checks that the file's dimensions are the suite's; Errors name `source` (the file).
std::unique_ptr<TaskSuite> make_suite(const core::DemoSetSpec& spec, const std::string& source);

}  // namespace itorl::envs

// Registration at load time, for a domain in a plugin library (`itorl train --plugin libmine.so`)
// or in its own files. MAKE is a function returning the envs::Domain:
//
//   envs::Domain point_reach_domain();
//   ITORL_REGISTER_DOMAIN(point_reach_domain);
//
// Registration errors are reported, not thrown: an exception must not escape a static
// initialiser (or unwind through dlopen).
#define ITORL_DOMAIN_CONCAT_(a, b) a##b
#define ITORL_DOMAIN_CONCAT(a, b) ITORL_DOMAIN_CONCAT_(a, b)
#define ITORL_REGISTER_DOMAIN(MAKE)                                                \
  static const bool ITORL_DOMAIN_CONCAT(itorl_registered_domain_, __LINE__) = [] { \
    try {                                                                          \
      ::itorl::envs::SuiteRegistry::global().add(MAKE());                          \
    } catch (const std::exception& e) {                                            \
      ::itorl::envs::SuiteRegistry::global().report_error(e.what());               \
    }                                                                              \
    return true;                                                                   \
  }()
