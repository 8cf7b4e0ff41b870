#pragma once
// The configuration of the itorl command line: every key, its default, and how a suite's
// preset fills in the sizes and task-dependent settings the user did not set.

#include <string>
#include <vector>

#include "core/config.h"

namespace itorl::tools {

/// The schema: top-level seed and threads, section "suite" (envs::SuiteOptions) and section
/// "maze" (envs::MazeOptions without coordinates and obstacles, which the suite name decides).
nlohmann::json config_defaults();

/// Builds the configuration: defaults, then `config_file` (if not empty), then each of `sets`
/// ("a.b=value"), then the preset of the chosen suite for the keys still unset.
core::Config load_config(const std::string& config_file, const std::vector<std::string>& sets);

}  // namespace itorl::tools
