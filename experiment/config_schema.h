#pragma once
// The configuration of a run (the run layer's schema, which the command line and train_run
// callers share): every key, its default and range, and how a suite's preset fills in the sizes
// and task-dependent settings the user did not set.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/config.h"

namespace itorl::experiment {

/// The schema for `method` on `suite`: top-level keys, sections "suite" (envs::SuiteOptions),
/// the suite's domain section (e.g. "maze": its registered defaults), "actor" and "critic"
/// (`arch` and that architecture's options; without `actor_arch` / `critic_arch`, the method's
/// own), "sac", "bc", "reward", "replay", "train", "eval".
nlohmann::json config_defaults(const std::string& method = "daac",
                               const std::optional<std::string>& actor_arch = std::nullopt,
                               const std::optional<std::string>& critic_arch = std::nullopt,
                               const std::string& suite = "maze/single/noobs/coord");

/// The valid interval of every numeric framework key (seed, threads, ranks, suite.*, sac.*,
/// bc.*, reward.*, replay.*, train.*, eval.*), in core::Config::set_ranges' form.
nlohmann::json config_ranges();

/// A preset that names the size of a whole run, not only its data: the networks at the
/// architectures' sizes of that name (models::Registry::add_actor), the training budget and the
/// evaluation. "paper" and "medium" (and a domain's own names) have none: the paper's networks
/// and TrainOptions' budget.
struct RunSize {
  std::string preset;
  std::string duration;    ///< how long a run takes on one core, e.g. "about a minute"
  nlohmann::json overlay;  ///< the train, eval and sac keys it sets (as a preset)
};
const std::vector<RunSize>& run_sizes();
/// The run size named `preset`; null if the preset names none.
const RunSize* run_size(const std::string& preset);
/// Refuses a new run whose size nobody chose: `config` at its domain's default preset when that
/// preset names no run size (the built-in domains' "paper": the paper's networks and budget,
/// hours), and none of the caller's `sets` ("key=value") names suite.preset. Call it when no
/// config file was given. The error offers the
/// domain's presets that are whole small runs, each in the caller's words (`set_preset(p)`:
/// "--set suite.preset=p"), and `or_file` (the caller's way to give a config file).
void refuse_unchosen_run_size(const core::Config& config, const std::vector<std::string>& sets,
                              const std::function<std::string(const std::string&)>& set_preset,
                              const std::string& or_file);
/// The run-size overlay of `preset` for these architectures ("": none): the budget and the
/// actor's and critic's sizes. {} if the preset names no run size.
nlohmann::json run_size_overlay(const std::string& preset, const std::string& actor_arch,
                                const std::string& critic_arch);

/// Everything a config names that is checked only when built: the suite with its domain
/// section, and (for a suite's own demos) the networks of the method's architectures. An Error
/// names the key.
void check_config(const core::Config& config);

/// Builds the configuration: loads the `plugins` it names, then defaults for its method and
/// architectures, then `config_file` (if not empty), then each of `sets` ("a.b=value"), then
/// for the keys still unset the run size of the chosen preset (run_size_overlay), the suite's
/// preset and the method's. `plugins` (--plugin)
/// are added to the config's own, as absolute paths. Every framework number is checked
/// against config_ranges() as it is merged.
core::Config load_config(const std::string& config_file, const std::vector<std::string>& sets,
                         const std::vector<std::string>& plugins = {});

/// A run's own config.json (resume, eval, render): as load_config without the presets. The run
/// wrote every key it had, so a key the file lacks was added since and takes its default, which
/// is how the run ran, never a preset's newer value (control/reacher's feature scale, say).
core::Config load_run_config(const std::string& run_config, const std::vector<std::string>& sets,
                             const std::vector<std::string>& plugins = {});

}  // namespace itorl::experiment
