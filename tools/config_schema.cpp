#include "tools/config_schema.h"

#include "envs/maze_options.h"
#include "envs/task_suite.h"

namespace itorl::tools {

nlohmann::json config_defaults() {
  nlohmann::json maze = envs::MazeOptions{};
  maze.erase("coordinates");  // from the suite name
  maze.erase("obstacles");
  return {{"seed", 0},     // every random draw derives from it (core::Rng::split)
          {"threads", 1},  // worker threads (env stepping; torch from the next layer on)
          {"suite", envs::SuiteOptions{}},
          {"maze", maze}};
}

core::Config load_config(const std::string& config_file, const std::vector<std::string>& sets) {
  core::Config config(config_defaults());
  if (!config_file.empty()) config.merge_file(config_file);
  for (const auto& s : sets) config.set(s);
  const auto name = config.get<std::string>("suite.name");
  const auto preset = config.get<std::string>("suite.preset");
  config.apply_preset(envs::suite_preset(name, preset), "preset " + preset + " of " + name);
  if (config.get<int>("threads") < 1) throw core::Error("", "threads", "must be at least 1");
  return config;
}

}  // namespace itorl::tools
