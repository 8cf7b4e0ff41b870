#include "experiment/plugins.h"

#include <vector>

#include "core/error.h"
#include "core/plugin.h"
#include "envs/registry.h"
#include "models/registry.h"

namespace itorl::experiment {

void load_plugin(const std::string& path) {
  auto& models = models::Registry::global();
  auto& suites = envs::SuiteRegistry::global();
  auto registered = [&] {
    return models.actor_names().size() + models.critic_names().size() + suites.domains().size();
  };
  const size_t before = registered();
  // The plugin's static initialisers register what it holds; their errors are reported to the
  // registries (an exception must not unwind through dlopen): this library's are the new ones.
  models.take_errors();
  const size_t suite_errors = suites.errors().size();
  if (!core::open_library(path)) return;
  std::vector<std::string> errors = models.take_errors();
  for (size_t i = suite_errors; i < suites.errors().size(); ++i)
    errors.push_back(suites.errors()[i]);
  if (!errors.empty()) {
    std::string all;
    for (const auto& e : errors) all += (all.empty() ? "" : "; ") + e;
    throw core::Error(path, "plugin", all);
  }
  if (registered() == before)
    throw core::Error(path, "plugin",
                      "loaded, but it registers no architecture or domain (use "
                      "ITORL_REGISTER_ACTOR / ITORL_REGISTER_CRITIC from models/registry.h or "
                      "ITORL_REGISTER_DOMAIN from envs/registry.h)");
}

}  // namespace itorl::experiment
