// Maze micro-benchmarks: one env step with the 8-ray view (with and without obstacles) and one
// maze generation. Run: build/benchmarks/itorl_bench --benchmark_filter=Maze

#include <benchmark/benchmark.h>

#include "core/rng.h"
#include "envs/maze/maze_env.h"
#include "envs/maze/maze_suite.h"

namespace {
using namespace itorl;

// A long obstacle-suite demo and an env on its map; with_obstacles picks the episode seed with
// the most obstacles among the first 100, so the obstacle case always has some to test against.
struct Fixture {
  explicit Fixture(bool with_obstacles) {
    envs::SuiteOptions s;
    s.name = with_obstacles ? "maze/single/obs/coord" : "maze/single/noobs/coord";
    s.train_demos_per_map = 30;
    s.new_demos_per_map = 0;
    envs::MazeOptions o;
    o.view_length = 5.0;  // the paper's l for every task but noobs/coord: the costlier view
    set = envs::MazeSuite(s, o).generate(1, nullptr);
    o.obstacles = with_obstacles;
    env = std::make_unique<envs::MazeEnv>(o);
    for (const auto& d : set.demos)
      if (!demo || d.length() > demo->length()) demo = &d;
    task.info = demo->task;
    task.demo = demo;
    task.time_limit = 1 << 30;
    size_t most = 0;
    for (uint64_t seed = 0; seed < 100 && with_obstacles; ++seed) {
      env->reset(task, seed);
      if (env->obstacles().size() > most) {
        most = env->obstacles().size();
        episode_seed = seed;
      }
    }
  }
  core::DemoSet set;
  const core::Demo* demo = nullptr;
  std::unique_ptr<envs::MazeEnv> env;
  envs::Task task;
  uint64_t episode_seed = 0;
};

// Replays random small moves around the demo; a crash resets (reset cost included, rarely hit).
void BM_MazeStep(benchmark::State& state) {
  Fixture f(state.range(0) != 0);
  f.env->reset(f.task, f.episode_seed);
  core::Rng rng(3);
  std::vector<Eigen::VectorXf> actions;
  for (int i = 0; i < 1024; ++i)
    actions.push_back(Eigen::Vector2f(static_cast<float>(rng.uniform(-0.2, 0.2)),
                                      static_cast<float>(rng.uniform(-0.2, 0.2))));
  size_t i = 0;
  int64_t resets = 0;
  for (auto _ : state) {
    const auto r = f.env->step(actions[i++ & 1023]);
    benchmark::DoNotOptimize(r.observation.data());
    if (r.terminated || r.truncated) {
      f.env->reset(f.task, f.episode_seed);
      ++resets;
    }
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["obstacles"] = static_cast<double>(f.env->obstacles().size());
  state.counters["walls"] = static_cast<double>(f.env->layout().walls().size());
  state.counters["resets"] = static_cast<double>(resets);
}
BENCHMARK(BM_MazeStep)->ArgName("obstacles")->Arg(0)->Arg(1);

void BM_MazeGenerate(benchmark::State& state) {
  uint64_t seed = 0;
  for (auto _ : state) {
    auto layout = envs::MazeLayout::generate(seed++);
    benchmark::DoNotOptimize(layout.walls().data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_MazeGenerate);

// Generation plus rebuilding an env's Box2D walls: what a multi-map reset pays on a map change.
void BM_MazeResetNewMap(benchmark::State& state) {
  envs::MazeEnv env({});
  envs::Task t;
  t.info.start = {0, 0};
  t.info.goal = {11, 11};
  uint64_t seed = 0;
  for (auto _ : state) {
    t.info.map_seed = seed++;
    benchmark::DoNotOptimize(env.reset(t, 0).data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_MazeResetNewMap);

}  // namespace
