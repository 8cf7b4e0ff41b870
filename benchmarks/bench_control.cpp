// Control micro-benchmarks: one env step of Reacher (2 RK4 steps of 0.01 s) and Pusher (5 Euler
// steps of 0.01 s with contacts) under random actions, a reset (its cost included) at each
// episode's end.
// Run: build/benchmarks/itorl_bench --benchmark_filter='Reacher|Pusher'

#include <benchmark/benchmark.h>

#include "core/rng.h"
#include "envs/control/control_env.h"

namespace {
using namespace itorl;

void control_steps(benchmark::State& state, envs::ControlKind kind) {
  envs::ControlEnv env(kind, envs::ControlOptions{});
  core::Rng rng(1);
  const int A = env.spec().action_dim;
  // Actions drawn up front: the benchmark measures the simulation, not the generator.
  std::vector<Eigen::VectorXf> actions(997, Eigen::VectorXf(A));
  for (auto& a : actions)
    for (int i = 0; i < A; ++i)
      a[i] = static_cast<float>(rng.uniform(env.spec().action_low[static_cast<size_t>(i)],
                                            env.spec().action_high[static_cast<size_t>(i)]));
  uint64_t episode = 0;
  env.reset(envs::Task{}, episode);
  size_t k = 0;
  for (auto _ : state) {
    const auto r = env.step(actions[k]);
    benchmark::DoNotOptimize(r.observation.data());
    if (++k == actions.size()) k = 0;
    if (r.terminated || r.truncated) env.reset(envs::Task{}, ++episode);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_ReacherStep(benchmark::State& state) { control_steps(state, envs::ControlKind::kReacher); }
void BM_PusherStep(benchmark::State& state) { control_steps(state, envs::ControlKind::kPusher); }
BENCHMARK(BM_ReacherStep)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PusherStep)->Unit(benchmark::kMicrosecond);

}  // namespace
