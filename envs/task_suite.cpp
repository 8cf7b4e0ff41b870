#include "envs/task_suite.h"

#include "core/error.h"
#include "envs/maze_suite.h"

namespace itorl::envs {

const std::vector<std::string>& suite_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const char* maps : {"single", "multi"})
      for (const char* obstacles : {"noobs", "obs"})
        for (const char* coords : {"coord", "nocoord"})
          out.push_back(std::string("maze/") + maps + "/" + obstacles + "/" + coords);
    return out;
  }();
  return names;
}

bool is_suite(const std::string& name) {
  for (const auto& n : suite_names())
    if (n == name) return true;
  return false;
}

namespace {

[[noreturn]] void unknown_suite(const std::string& name) {
  std::string list;
  for (const auto& n : suite_names()) list += (list.empty() ? "" : ", ") + n;
  throw core::Error("", "suite", "unknown suite '" + name + "' (known: " + list + ")");
}

}  // namespace

nlohmann::json suite_preset(const std::string& name, const std::string& preset) {
  bool multi = false, obstacles = false, coordinates = false;
  if (!parse_maze_name(name, &multi, &obstacles, &coordinates)) unknown_suite(name);
  nlohmann::json sizes;
  // {maps, train per map, new_demo per map, new maps, demos per new map}
  if (preset == "paper") {
    // Paper App. D.1: one map with 290 demos (90 % train); 240 maps with 10 training demos
    // each plus held-out demos, and 10 new maps.
    sizes = multi ? nlohmann::json{240, 10, 2, 10, 10} : nlohmann::json{1, 261, 29, 0, 0};
  } else if (preset == "small") {
    sizes = multi ? nlohmann::json{12, 5, 1, 2, 5} : nlohmann::json{1, 45, 20, 0, 0};
  } else if (preset == "tiny") {
    sizes = multi ? nlohmann::json{3, 3, 1, 1, 2} : nlohmann::json{1, 8, 2, 0, 0};
  } else {
    throw core::Error("", "suite.preset",
                      "unknown preset '" + preset + "' (known: paper, small, tiny)");
  }
  return {{"suite",
           {{"maps", sizes[0]},
            {"train_demos_per_map", sizes[1]},
            {"new_demos_per_map", sizes[2]},
            {"new_maps", sizes[3]},
            {"new_map_demos", sizes[4]}}},
          // Paper App. D.1: view length 1.5 for the coordinate task without obstacles, else 5.
          {"maze", {{"view_length", (coordinates && !obstacles) ? 1.5 : 5.0}}}};
}

std::unique_ptr<TaskSuite> make_suite(const SuiteOptions& suite, const nlohmann::json& env) {
  if (!is_suite(suite.name)) unknown_suite(suite.name);
  return std::make_unique<MazeSuite>(suite, env.get<MazeOptions>());
}

std::unique_ptr<TaskSuite> make_suite(const core::DemoSetSpec& spec, const std::string& source) {
  SuiteOptions suite;
  suite.name = spec.suite;
  std::unique_ptr<TaskSuite> out;
  try {
    if (!is_suite(spec.suite)) unknown_suite(spec.suite);
    out = make_suite(suite, spec.env_options);
  } catch (const core::Error& e) {
    throw core::Error(source, "env_options", e.what());
  } catch (const nlohmann::json::exception& e) {
    throw core::Error(source, "env_options", std::string("not valid env options: ") + e.what());
  }
  const EnvSpec& s = out->spec();
  auto check = [&](const char* field, int file_value, int suite_value) {
    if (file_value != suite_value)
      throw core::Error(source, field,
                        "expected " + std::to_string(suite_value) + " for suite " + spec.suite +
                            ", the file says " + std::to_string(file_value));
  };
  check("observation_dim", spec.observation_dim, s.observation_dim);
  check("action_dim", spec.action_dim, s.action_dim);
  check("feature_dim", spec.feature_dim, s.feature_dim);
  check("task_param_dim", spec.task_param_dim, s.task_param_dim);
  return out;
}

}  // namespace itorl::envs
