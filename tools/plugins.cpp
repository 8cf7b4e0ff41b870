#include "tools/plugins.h"

#include "core/error.h"
#include "core/plugin.h"
#include "envs/registry.h"
#include "models/registry.h"

namespace itorl::tools {

void load_plugin(const std::string& path) {
  auto& models = models::Registry::global();
  auto& suites = envs::SuiteRegistry::global();
  auto registered = [&] {
    return models.actor_names().size() + models.critic_names().size() + suites.domains().size();
  };
  const size_t before = registered();
  // The plugin's static initialisers register what it holds; their errors are reported to the
  // registries (an exception must not unwind through dlopen).
  models.take_errors();
  suites.take_errors();
  if (!core::open_library(path)) return;
  auto errors = models.take_errors();
  for (auto& e : suites.take_errors()) errors.push_back(std::move(e));
  if (!errors.empty()) throw core::Error(path, "plugin", errors.front());
  if (registered() == before)
    throw core::Error(path, "plugin",
                      "loaded, but it registers no architecture or domain (use "
                      "ITORL_REGISTER_ACTOR / ITORL_REGISTER_CRITIC from models/registry.h or "
                      "ITORL_REGISTER_DOMAIN from envs/registry.h)");
}

}  // namespace itorl::tools
