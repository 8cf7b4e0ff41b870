#include <gtest/gtest.h>

#include <set>

#include "core/rng.h"
#include "envs/maze/maze_suite.h"
#include "envs/vec_env.h"

using namespace itorl;

TEST(VecEnv, ParallelStepsEqualSteppingOneByOne) {
  envs::SuiteOptions s;
  s.name = "maze/multi/obs/coord";
  s.maps = 3;
  s.train_demos_per_map = 3;
  s.new_demos_per_map = 0;
  envs::MazeSuite suite(s, {});
  const core::DemoSet set = suite.generate(4, nullptr);
  const int n = 6;

  auto make = [&] {
    std::vector<std::unique_ptr<envs::Env>> envs;
    for (int i = 0; i < n; ++i) envs.push_back(suite.make_env());
    return envs;
  };
  envs::VecEnv parallel(make(), 99, 3);
  envs::VecEnv serial(make(), 99, 1);
  std::vector<envs::Task> tasks(n);
  for (int i = 0; i < n; ++i) {
    tasks[static_cast<size_t>(i)].info = set.demos[static_cast<size_t>(i)].task;
    tasks[static_cast<size_t>(i)].demo = &set.demos[static_cast<size_t>(i)];
  }
  const auto a0 = parallel.reset_all(tasks);
  std::vector<Eigen::VectorXf> b0;
  for (int i = 0; i < n; ++i) b0.push_back(serial.reset(i, tasks[static_cast<size_t>(i)]));
  for (int i = 0; i < n; ++i) ASSERT_EQ(a0[static_cast<size_t>(i)], b0[static_cast<size_t>(i)]);

  core::Rng rng(1);
  for (int step = 0; step < 30; ++step) {
    core::MatrixRF actions(n, 2);
    for (int i = 0; i < n; ++i)
      actions.row(i) << static_cast<float>(rng.uniform(-0.3, 0.3)),
          static_cast<float>(rng.uniform(-0.3, 0.3));
    const auto a = parallel.step(actions);
    const auto b = serial.step(actions);
    for (int i = 0; i < n; ++i) {
      const auto &x = a[static_cast<size_t>(i)], &y = b[static_cast<size_t>(i)];
      ASSERT_EQ(x.observation, y.observation);
      ASSERT_EQ(x.reward, y.reward);
      ASSERT_EQ(x.terminated, y.terminated);
      ASSERT_EQ(x.truncated, y.truncated);
      if (x.terminated || x.truncated) {
        parallel.reset(i, tasks[static_cast<size_t>(i)]);
        serial.reset(i, tasks[static_cast<size_t>(i)]);
      }
    }
  }
}

TEST(VecEnv, EachEnvHasItsOwnStream) {
  envs::SuiteOptions s;
  s.name = "maze/single/obs/coord";
  s.train_demos_per_map = 1;
  s.new_demos_per_map = 0;
  envs::MazeOptions maze;
  maze.max_goal_distance = 0;
  envs::MazeSuite suite(s, maze);
  core::DemoSet set = suite.generate(8, nullptr);
  // The longest demo of a few, so that obstacles are likely.
  for (uint64_t seed = 9; set.demos[0].length() < 60 && seed < 100; ++seed)
    set = suite.generate(seed, nullptr);
  std::vector<std::unique_ptr<envs::Env>> list;
  for (int i = 0; i < 8; ++i) list.push_back(suite.make_env());
  envs::VecEnv vec(std::move(list), 5, 2);
  std::vector<envs::Task> tasks(8);
  for (auto& t : tasks) {
    t.info = set.demos[0].task;
    t.demo = &set.demos[0];
  }
  vec.reset_all(tasks);
  std::set<std::vector<double>> layouts;
  for (int i = 0; i < 8; ++i) {
    std::vector<double> key;
    for (const auto& o : dynamic_cast<envs::MazeEnv&>(vec.env(i)).obstacles())
      key.push_back(o.corners[0].x());
    layouts.insert(key);
  }
  EXPECT_GT(layouts.size(), 1u);
}
