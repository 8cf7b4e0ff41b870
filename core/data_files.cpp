#include "core/data_files.h"

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "core/error.h"

#ifndef ITORL_SOURCE_DATA_DIR
#error "ITORL_SOURCE_DATA_DIR is set by core/CMakeLists.txt"
#endif

namespace itorl::core {
namespace {

std::vector<std::string> folders() {
  std::vector<std::string> out;
  if (const char* env = std::getenv("ITORL_DATA_DIR"); env && *env) out.emplace_back(env);
  out.emplace_back(ITORL_SOURCE_DATA_DIR);
  out.emplace_back(ITORL_INSTALL_DATA_DIR);
  return out;
}

}  // namespace

std::string data_search_path() {
  std::string path;
  for (const auto& f : folders()) path += (path.empty() ? "" : ":") + f;
  return path;
}

std::string data_file(const std::string& relative, const std::string& field) {
  for (const auto& f : folders()) {
    const std::filesystem::path p = std::filesystem::path(f) / relative;
    if (std::filesystem::exists(p)) return p.string();
  }
  throw Error(relative, field, "not found in itorl's data folders (" + data_search_path() + ")");
}

std::string source_studies_folder() {
  return (std::filesystem::path(ITORL_SOURCE_DATA_DIR).parent_path() / "benchmarks" / "studies")
      .string();
}

}  // namespace itorl::core
