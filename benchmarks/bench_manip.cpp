// Manipulation micro-benchmarks: one env step (5 ODE steps of 0.01 s with collisions) replaying
// each expert's demonstration, one benchmark per task.
// Run: build/benchmarks/itorl_bench --benchmark_filter=ManipStep

#include <benchmark/benchmark.h>

#include "core/rng.h"
#include "envs/manip/manip_suite.h"

namespace {
using namespace itorl;

// Replays one demo of the task over and over: the steps the expert made (approach, grasp,
// carry, place), with a reset (its cost included) at the demo's end.
void BM_ManipStep(benchmark::State& state, const char* suite_name) {
  envs::SuiteOptions s;
  s.name = suite_name;
  s.train_demos_per_map = 1;
  s.new_demos_per_map = 0;
  const envs::ManipSuite suite(s, envs::ManipOptions{});
  const core::DemoSet set = suite.generate(1, nullptr);
  const core::Demo& demo = set.demos[0];
  envs::ManipEnv env(envs::ManipOptions{}, suite_name);
  envs::Task task;
  task.info = demo.task;
  task.time_limit = demo.length();
  env.reset(task, 0);
  int t = 0;
  for (auto _ : state) {
    const auto r = env.step(demo.actions.row(t).transpose());
    benchmark::DoNotOptimize(r.observation.data());
    if (++t == demo.length() || r.terminated || r.truncated) {
      env.reset(task, 0);
      t = 0;
    }
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["demo_steps"] = demo.length();
}
BENCHMARK_CAPTURE(BM_ManipStep, grasp, "manip/grasp")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ManipStep, stack, "manip/stack")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ManipStep, collect, "manip/collect")->Unit(benchmark::kMicrosecond);

}  // namespace
