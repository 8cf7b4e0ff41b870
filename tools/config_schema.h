#pragma once
// The configuration of the itorl command line: every key, its default, and how a suite's
// preset fills in the sizes and task-dependent settings the user did not set.

#include <optional>
#include <string>
#include <vector>

#include "core/config.h"

namespace itorl::tools {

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

/// Everything a config names that is checked only when built: the suite with its domain
/// section, and (for a suite's own demos) the networks of the method's architectures. An Error
/// names the key.
void check_config(const core::Config& config);

/// Builds the configuration: loads the `plugins` it names, then defaults for its method and
/// architectures, then `config_file` (if not empty), then each of `sets` ("a.b=value"), then
/// the method's and the chosen suite's presets for the keys still unset. `plugins` (--plugin)
/// are added to the config's own, as absolute paths. Every framework number is checked
/// against config_ranges() as it is merged.
core::Config load_config(const std::string& config_file, const std::vector<std::string>& sets,
                         const std::vector<std::string>& plugins = {});

/// A run's own config.json (resume, eval, render): as load_config without the presets. The run
/// wrote every key it had, so a key the file lacks was added since and takes its default, which
/// is how the run ran, never a preset's newer value (control/reacher's feature scale, say).
core::Config load_run_config(const std::string& run_config, const std::vector<std::string>& sets,
                             const std::vector<std::string>& plugins = {});

}  // namespace itorl::tools
