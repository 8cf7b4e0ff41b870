#include <gtest/gtest.h>

#include <set>

#include "core/error.h"
#include "envs/maze/maze_suite.h"
#include "envs/registry.h"

using namespace itorl;

namespace {

envs::SuiteOptions preset_options(const std::string& name, const std::string& preset) {
  nlohmann::json j = envs::SuiteOptions{};
  j["name"] = name;
  j["preset"] = preset;
  j.update(envs::suite_preset(name, preset).at("suite"));
  return j.get<envs::SuiteOptions>();
}

nlohmann::json maze_options(const std::string& name, const std::string& preset) {
  nlohmann::json maze = envs::MazeOptions{};
  maze.update(envs::suite_preset(name, preset).at("maze"));
  return maze;
}

// The registered suites of the maze domain (other domains register theirs beside them).
std::vector<std::string> maze_suites() {
  const auto& suites = envs::SuiteRegistry::global().domain_of("maze/single/noobs/coord").suites;
  std::vector<std::string> names;
  for (const auto& s : suites) names.push_back(s.name);
  return names;
}

}  // namespace

TEST(TaskSuite, EightMazeSuites) {
  EXPECT_EQ(maze_suites().size(), 8u);
  for (const auto& name : maze_suites()) EXPECT_EQ(name.rfind("maze/", 0), 0u) << name;
  EXPECT_TRUE(envs::is_suite("maze/multi/obs/nocoord"));
  EXPECT_FALSE(envs::is_suite("maze/multi/obs"));
  try {
    envs::suite_preset("maze/single/obstacles/coord", "paper");
    FAIL();
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("maze/single/obs/coord"),
              std::string::npos);  // lists names
  }
}

TEST(TaskSuite, ExpertReachesTheGoalInEveryTaskOfEveryPreset) {
  for (const auto& name : maze_suites())
    for (const std::string preset : {"tiny", "small", "medium", "paper"}) {
      const auto s = preset_options(name, preset);
      const auto suite = envs::make_suite(s, maze_options(name, preset));
      const core::DemoSet set = suite->generate(11, nullptr);
      set.validate(name);
      const int train = s.maps * s.train_demos_per_map, held = s.maps * s.new_demos_per_map;
      ASSERT_EQ(set.indices(core::kSplitTrain).size(), static_cast<size_t>(train))
          << name << " " << preset;
      ASSERT_EQ(set.indices(core::kSplitNewDemo).size(), static_cast<size_t>(held));
      ASSERT_EQ(set.indices(core::kSplitNewMap).size(),
                static_cast<size_t>(s.new_maps * s.new_map_demos));
      for (const auto& d : set.demos) {
        const int T = d.length();
        ASSERT_GE(T, 1);
        ASSERT_EQ(d.terminations.back(), 1) << name;
        ASSERT_EQ(d.rewards.back(), 1.0) << name;  // success, not death
        for (int t = 0; t + 1 < T; ++t) ASSERT_EQ(d.terminations[static_cast<size_t>(t)], 0);
        const Eigen::Vector2f end = d.features.row(T).transpose();
        const Eigen::Vector2f goal(static_cast<float>(d.task.goal[0]),
                                   static_cast<float>(d.task.goal[1]));
        ASSERT_LT((end - goal).norm(), 0.5f);
        ASSERT_LE(T, 2 * (envs::MazeOptions{}.max_goal_distance + 2) + 2);
      }
    }
}

TEST(TaskSuite, EnlargingTheHeldOutSplitsLeavesTheTrainingDemosAsTheyWere) {
  // Each map and each goal draws from its own stream: a bigger evaluation (more new demos per
  // map, more new maps) trains on exactly the same demos.
  const std::string name = "maze/multi/obs/coord";
  const auto s = preset_options(name, "small");
  auto bigger = s;
  bigger.new_demos_per_map = 9;
  bigger.new_maps = 10;
  bigger.new_map_demos = 10;
  const auto a = envs::make_suite(s, maze_options(name, "small"))->generate(3, nullptr);
  const auto b = envs::make_suite(bigger, maze_options(name, "small"))->generate(3, nullptr);
  const auto ta = a.indices(core::kSplitTrain), tb = b.indices(core::kSplitTrain);
  ASSERT_EQ(ta.size(), tb.size());
  for (size_t i = 0; i < ta.size(); ++i) {
    const auto &da = a.demos[static_cast<size_t>(ta[i])], &db = b.demos[static_cast<size_t>(tb[i])];
    EXPECT_EQ(da.observations, db.observations) << "train demo " << i;
    EXPECT_EQ(da.actions, db.actions) << "train demo " << i;
    EXPECT_EQ(da.task.map_seed, db.task.map_seed);
  }
  EXPECT_EQ(b.indices(core::kSplitNewDemo).size(), 12u * 9);
  EXPECT_EQ(b.indices(core::kSplitNewMap).size(), 100u);
  // The first new maps are the same maps and demos as before.
  const auto na = a.indices(core::kSplitNewMap), nb = b.indices(core::kSplitNewMap);
  EXPECT_EQ(a.demos[static_cast<size_t>(na[0])].task.map_seed,
            b.demos[static_cast<size_t>(nb[0])].task.map_seed);
}

TEST(TaskSuite, SameSeedSameDemosAndNewMapsAreNew) {
  const std::string name = "maze/multi/obs/nocoord";
  const auto s = preset_options(name, "tiny");
  const auto suite = envs::make_suite(s, maze_options(name, "tiny"));
  const auto a = suite->generate(5, nullptr), b = suite->generate(5, nullptr),
             c = suite->generate(6, nullptr);
  ASSERT_EQ(a.demos.size(), b.demos.size());
  for (size_t i = 0; i < a.demos.size(); ++i) {
    EXPECT_EQ(a.demos[i].observations, b.demos[i].observations);
    EXPECT_EQ(a.demos[i].task.goal, b.demos[i].task.goal);
  }
  EXPECT_NE(a.demos[0].task.map_seed, c.demos[0].task.map_seed);
  std::set<uint64_t> train_maps, new_maps;
  for (const auto& d : a.demos)
    (d.task.split == core::kSplitNewMap ? new_maps : train_maps).insert(d.task.map_seed);
  EXPECT_EQ(train_maps.size(), static_cast<size_t>(s.maps));
  EXPECT_EQ(new_maps.size(), static_cast<size_t>(s.new_maps));
  for (uint64_t m : new_maps) EXPECT_EQ(train_maps.count(m), 0u);
}

TEST(TaskSuite, ObservationsFollowTheTask) {
  for (const auto& name : maze_suites()) {
    const auto suite = envs::make_suite(preset_options(name, "tiny"), maze_options(name, "tiny"));
    const bool coord = name.find("nocoord") == std::string::npos;
    EXPECT_EQ(suite->spec().observation_dim, coord ? 10 : 8) << name;
    EXPECT_EQ(suite->spec().task_param_dim, 2 + 288);
    const auto options = suite->env_options();
    EXPECT_EQ(options.at("obstacles").get<bool>(), name.find("/obs/") != std::string::npos);
    const double view = options.at("view_length").get<double>();
    EXPECT_EQ(view,
              name == "maze/single/noobs/coord" || name == "maze/multi/noobs/coord" ? 1.5 : 5.0);
  }
}

TEST(TaskSuite, GoalsAreSpreadOverTheReachableCells) {
  const std::string name = "maze/single/noobs/coord";
  auto s = preset_options(name, "paper");
  const auto set = envs::make_suite(s, maze_options(name, "paper"))->generate(3, nullptr);
  std::set<std::pair<int, int>> cells;
  for (const auto& d : set.demos)
    cells.insert({static_cast<int>(std::floor(d.task.goal[0] / 2)),
                  static_cast<int>(std::floor(d.task.goal[1] / 2))});
  const auto layout = envs::MazeLayout::generate(set.demos[0].task.map_seed);
  EXPECT_EQ(cells.size(), envs::goal_cells(layout, envs::MazeOptions{}.max_goal_distance).size());
}

TEST(TaskSuite, BadSizesAreErrors) {
  auto s = preset_options("maze/single/obs/coord", "tiny");
  s.train_demos_per_map = 0;
  EXPECT_THROW(envs::make_suite(s, maze_options(s.name, "tiny")), core::Error);
}
