#pragma once
// Plugins: shared libraries that register architectures (ITORL_REGISTER_ACTOR / _CRITIC) and
// domains (ITORL_REGISTER_DOMAIN) when they load.

#include <string>

namespace itorl::experiment {

/// Loads a plugin library. An Error names the file and says why when it cannot be loaded, when
/// a registration in it failed, or when it registers nothing. Loading the same file twice is
/// harmless.
void load_plugin(const std::string& path);

}  // namespace itorl::experiment
