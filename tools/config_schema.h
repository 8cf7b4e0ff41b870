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

/// Builds the configuration: loads the `plugins` it names, then defaults for its method and
/// architectures, then `config_file` (if not empty), then each of `sets` ("a.b=value"), then
/// the method's and the chosen suite's presets for the keys still unset. `plugins` (--plugin)
/// are added to the config's own, as absolute paths.
core::Config load_config(const std::string& config_file, const std::vector<std::string>& sets,
                         const std::vector<std::string>& plugins = {});

}  // namespace itorl::tools
