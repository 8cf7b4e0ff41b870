#include "core/plugin.h"

#include <dlfcn.h>

#include <filesystem>
#include <mutex>
#include <set>

#include "core/error.h"

namespace itorl::core {

bool open_library(const std::string& path) {
  namespace fs = std::filesystem;
  static std::mutex mutex;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mutex);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw Error(path, "plugin", "no such file (a shared library built against itorl)");
  const std::string key = fs::canonical(path).string();
  if (loaded.count(key)) return false;
  void* handle = dlopen(key.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* why = dlerror();
    throw Error(path, "plugin",
                std::string("cannot load: ") + (why ? why : "unknown dlopen error"));
  }
  loaded.insert(key);
  return true;
}

}  // namespace itorl::core
