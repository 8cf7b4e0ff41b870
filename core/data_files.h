#pragma once
// The files itorl ships beside its code (data/: the trained Pusher expert), found from a build
// tree and from an installed package alike.

#include <string>

namespace itorl::core {

/// The folders searched, in order: $ITORL_DATA_DIR if set; the source tree's data/ (a build
/// tree); the installed share/itorl (cmake --install).
std::string data_search_path();

/// The first of those folders holding `relative` (a file or folder), joined with it; an Error
/// naming `field` and every folder searched if none does.
std::string data_file(const std::string& relative, const std::string& field);

/// benchmarks/studies of the source tree itorl was built from: where `itorl study NAME` finds a
/// bare study name after the working folder's own benchmarks/studies (and benchmarks/suites).
std::string source_studies_folder();

}  // namespace itorl::core
