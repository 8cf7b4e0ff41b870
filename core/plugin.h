#pragma once
// core::open_library: loads a shared library once per process (dlopen), for plugins whose static
// initialisers register architectures or domains. No torch here.

#include <string>

namespace itorl::core {

/// Loads the shared library at `path` (RTLD_NOW | RTLD_LOCAL); true if this call loaded it,
/// false if it was loaded before (the same file by any path). An Error names the file when it
/// does not exist or cannot be loaded (dlerror's reason). Thread-safe.
bool open_library(const std::string& path);

}  // namespace itorl::core
