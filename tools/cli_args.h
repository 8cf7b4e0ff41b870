#pragma once
// Argument parsing shared by the itorl subcommands.

#include <string>
#include <vector>

#include <cxxopts.hpp>

#include "core/error.h"

namespace itorl::tools {

/// Parses `args` (without the program and command names) for `command`; a cxxopts error becomes
/// a core::Error that points to `itorl <command> --help`.
inline cxxopts::ParseResult parse_args(cxxopts::Options& options, const std::string& command,
                                       const std::vector<std::string>& args) {
  std::vector<const char*> argv{command.c_str()};
  for (const auto& a : args) argv.push_back(a.c_str());
  try {
    return options.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const cxxopts::exceptions::exception& e) {
    throw core::Error("", command, std::string(e.what()) + " (see itorl " + command + " --help)");
  }
}

}  // namespace itorl::tools
