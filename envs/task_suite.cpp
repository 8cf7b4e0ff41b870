#include "envs/task_suite.h"

#include "core/error.h"

namespace itorl::envs {

void validate(const SuiteOptions& suite) {
  auto at_least = [](int v, const char* key, int least) {
    if (v < least)
      throw core::Error("", key,
                        "must be >= " + std::to_string(least) + ", got " + std::to_string(v));
  };
  if (suite.name.empty())
    throw core::Error("", "suite.name",
                      "not set: name a registered suite (`itorl info` lists them)");
  at_least(suite.maps, "suite.maps", 1);
  at_least(suite.train_demos_per_map, "suite.train_demos_per_map", 1);
  at_least(suite.new_demos_per_map, "suite.new_demos_per_map", 0);
  at_least(suite.new_maps, "suite.new_maps", 0);
  at_least(suite.new_map_demos, "suite.new_map_demos", 0);
}

core::DemoSetSpec demo_set_spec(const std::string& suite, const EnvSpec& spec,
                                const nlohmann::json& env_options) {
  core::DemoSetSpec s;
  s.suite = suite;
  s.env_options = env_options;
  s.observation_dim = spec.observation_dim;
  s.action_dim = spec.action_dim;
  s.feature_dim = spec.feature_dim;
  s.task_param_dim = spec.task_param_dim;
  s.feature_names = spec.feature_names;
  return s;
}

}  // namespace itorl::envs
