#include "tools/config_schema.h"

#include "algos/evaluator.h"
#include "algos/imitator_reward.h"
#include "algos/replay.h"
#include "algos/sac.h"
#include "algos/trainer.h"
#include "envs/maze_options.h"
#include "envs/task_suite.h"
#include "models/da_networks.h"

namespace itorl::tools {

nlohmann::json config_defaults() {
  nlohmann::json maze = envs::MazeOptions{};
  maze.erase("coordinates");  // from the suite name
  maze.erase("obstacles");
  return {{"seed", 0},     // every random draw derives from it (core::Rng::split)
          {"threads", 1},  // worker threads: env stepping and torch's intra-op work
          {"method", "daac"},
          {"demos", ""},  // a demo file to train on; "": generate the suite's demos from seed
          {"suite", envs::SuiteOptions{}},
          {"maze", maze},
          {"actor", models::DaActorOptions{}},
          {"critic", models::DaCriticOptions{}},
          {"sac", algos::SacOptions{}},
          {"reward", algos::RewardOptions{}},
          {"replay", algos::ReplayOptions{}},
          {"train", algos::TrainOptions{}},
          {"eval", algos::EvalOptions{}}};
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
