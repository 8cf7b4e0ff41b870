#include <gtest/gtest.h>

#include "core/demo.h"
#include "envs/maze/maze_env.h"
#include "envs/maze/maze_suite.h"
#include "envs/registry.h"

using namespace itorl;

namespace {

core::DemoSet obstacle_demos() {
  envs::SuiteOptions s;
  s.name = "maze/multi/obs/coord";
  s.maps = 4;
  s.train_demos_per_map = 10;
  s.new_demos_per_map = 0;
  envs::MazeOptions o;
  return envs::MazeSuite(s, o).generate(1, nullptr);
}

// Distance from the obstacle to the demo's path (polyline through its positions), sampled.
double distance_to_path(const envs::Obstacle& o, const core::MatrixRF& path) {
  double best = INFINITY;
  for (Eigen::Index k = 0; k + 1 < path.rows(); ++k) {
    const Eigen::Vector2d a(path(k, 0), path(k, 1)), b(path(k + 1, 0), path(k + 1, 1));
    for (int i = 0; i <= 100; ++i) best = std::min(best, o.distance(a + (b - a) * (i / 100.0)));
  }
  return best;
}

}  // namespace

TEST(MazeObstacles, LieOnTheDemoPathAndNeverAtTheStart) {
  const core::DemoSet set = obstacle_demos();
  const auto suite = envs::make_suite(set.spec, "test");
  auto base = suite->make_env();
  auto& env = dynamic_cast<envs::MazeEnv&>(*base);
  int placed = 0, blocking = 0;
  for (const auto& demo : set.demos) {
    envs::Task t;
    t.info = demo.task;
    t.demo = &demo;
    for (uint64_t seed = 0; seed < 10; ++seed) {
      env.reset(t, seed);
      ASSERT_LE(env.obstacles().size(), 4u);
      const Eigen::Vector2d start(demo.task.start[0], demo.task.start[1]);
      for (const auto& o : env.obstacles()) {
        ++placed;
        const double d = distance_to_path(o, demo.features);
        EXPECT_LE(d, 0.35 + 1e-6);  // touches the path or runs beside it
        blocking += d == 0.0;
        EXPECT_GE(o.distance(start), 0.1);
        // Its centre is at least start_clearance - half its length from the demo's start.
        Eigen::Vector2d centre = Eigen::Vector2d::Zero();
        for (const auto& c : o.corners) centre += c / 4;
        EXPECT_GE((centre - start).norm(), 2.0 - 0.65 - 1e-9);
        const Eigen::Vector2d goal(demo.task.goal[0], demo.task.goal[1]);
        EXPECT_GE(o.distance(goal), 0.5);
      }
    }
  }
  EXPECT_GT(placed, 50);
  EXPECT_NEAR(static_cast<double>(blocking) / placed, 0.8, 0.1);  // block_probability
}

TEST(MazeObstacles, AreDrawnPerEpisodeSeedAndAbsentWithoutADemo) {
  const core::DemoSet set = obstacle_demos();
  const auto suite = envs::make_suite(set.spec, "test");
  auto base = suite->make_env();
  auto& env = dynamic_cast<envs::MazeEnv&>(*base);
  const core::Demo& demo = *std::max_element(
      set.demos.begin(), set.demos.end(), [](auto& a, auto& b) { return a.length() < b.length(); });
  envs::Task t;
  t.info = demo.task;
  t.demo = &demo;
  std::vector<size_t> counts;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    env.reset(t, seed);
    counts.push_back(env.obstacles().size());
    const auto first = env.obstacles();
    env.reset(t, seed);  // same seed, same obstacles
    ASSERT_EQ(first.size(), env.obstacles().size());
    for (size_t i = 0; i < first.size(); ++i)
      EXPECT_EQ(first[i].corners[0], env.obstacles()[i].corners[0]);
  }
  EXPECT_NE(*std::min_element(counts.begin(), counts.end()),
            *std::max_element(counts.begin(), counts.end()));
  t.demo = nullptr;  // recording the expert: no obstacles
  env.reset(t, 3);
  EXPECT_TRUE(env.obstacles().empty());
}

TEST(MazeObstacles, ReplayingTheDemoIntoABlockingObstacleFails) {
  const core::DemoSet set = obstacle_demos();
  const auto suite = envs::make_suite(set.spec, "test");
  auto base = suite->make_env();
  auto& env = dynamic_cast<envs::MazeEnv&>(*base);
  int blocked_episodes = 0;
  for (const auto& demo : set.demos) {
    envs::Task t;
    t.info = demo.task;
    t.demo = &demo;
    for (uint64_t seed = 0; seed < 5; ++seed) {
      env.reset(t, seed);
      bool blocked = false;
      for (const auto& o : env.obstacles())
        blocked = blocked || distance_to_path(o, demo.features) == 0.0;
      bool success = false;
      for (int k = 0; k < demo.length(); ++k) {
        const auto r = env.step(demo.actions.row(k).transpose());
        if (r.terminated || r.truncated) {
          success = r.info.success;
          break;
        }
      }
      if (blocked) {
        ++blocked_episodes;
        EXPECT_FALSE(success);
      } else {
        EXPECT_TRUE(success);
      }
    }
  }
  EXPECT_GT(blocked_episodes, 10);
}

TEST(MazeObstacles, NoObstacleSuitesHaveNone) {
  envs::SuiteOptions s;
  s.name = "maze/single/noobs/coord";
  s.train_demos_per_map = 5;
  s.new_demos_per_map = 0;
  const auto set = envs::MazeSuite(s, {}).generate(2, nullptr);
  envs::MazeEnv env(set.spec.env_options.get<envs::MazeOptions>());
  for (const auto& demo : set.demos) {
    envs::Task t;
    t.info = demo.task;
    t.demo = &demo;
    env.reset(t, 1);
    EXPECT_TRUE(env.obstacles().empty());
  }
}
