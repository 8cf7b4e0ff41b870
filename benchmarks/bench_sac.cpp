// SAC and inference benchmarks at the paper's network sizes (actor 128-d, 3 encoder and 6
// cross-attention layers, 64 heads; critics 128-d, 4 + 4, 16 heads), state 10, action 2,
// demo length 40. torch runs on ITORL_THREADS threads (default 1).
//
//   SacUpdate:           the public reference's default shapes: 6 demos × 298 samples
//                        (256 transitions + 42 demo transitions each, 1788 rows), one update.
//   SacUpdatePaperBatch: the paper's batch: 256 over 5 demos (20 % of them demo transitions).
//   SacUpdateReduced:    the paper's batch with the acceptance run's reduced networks.
//   ...Autograd:         the same with torch's operator-by-operator layers (actor.fused and
//                        critic.fused false); the others run the default, the fused layers.
//   SacUpdateRecipe:     the reduced sizes without dropout (the maze studies' networks).
//   Inference:           one action for one state, the demo already encoded (the raw rows of
//                        DaActor::infer; ...Autograd: torch's layers).
//   InferenceRecipe:     collection's shape: 8 envs under 5 demos, the recipe's networks,
//                        sampled actions.
//
// The update benchmarks report the update's work (GFLOP, one update counted by
// models::FlopCounter), the rate it ran at (GFLOP/s) and that as a share of this machine's 1024²
// sgemm rate at the same thread count, measured once per process (peak_share, 1 = the peak).

#include <benchmark/benchmark.h>

#include <cstdlib>

#include "algos/policy.h"
#include "models/flop_counter.h"
#include "sac_fixture.h"

namespace {
using namespace itorl;
using namespace itorl::bench;

void run_updates(benchmark::State& state, int demos, int64_t per_demo,
                 const models::DaActorOptions& actor_options = {},
                 const models::DaCriticOptions& critic_options = {}) {
  set_threads();
  torch::manual_seed(0);
  const auto d = random_demos(demos);
  const auto batch = random_batch(d, per_demo);
  auto sac = make_sac(actor_options, critic_options);
  sac->update(batch);  // warm-up: allocations, OpenBLAS buffers
  double flops = 0;
  {
    itorl::models::FlopCounter counter;
    sac->update(batch);
    flops = counter.count().total();
  }
  static const double peak = itorl::models::sgemm_peak_gflops() * 1e9;  // threads set above
  for (auto _ : state) benchmark::DoNotOptimize(sac->update(batch));
  state.counters["GFLOP"] = flops / 1e9;
  state.counters["GFLOP/s"] =
      benchmark::Counter(flops / 1e9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["peak_share"] =
      benchmark::Counter(flops / peak, benchmark::Counter::kIsIterationInvariantRate);
  state.SetItemsProcessed(state.iterations());
  state.counters["rows"] = static_cast<double>(batch.observations.size(0));
  state.counters["threads"] = torch::get_num_threads();
}

void BM_SacUpdate(benchmark::State& state) { run_updates(state, 6, 298); }
BENCHMARK(BM_SacUpdate)->Unit(benchmark::kMillisecond)->MinTime(5.0);

void BM_SacUpdatePaperBatch(benchmark::State& state) { run_updates(state, 5, 51); }
BENCHMARK(BM_SacUpdatePaperBatch)->Unit(benchmark::kMillisecond)->MinTime(5.0);

// The reduced sizes of benchmarks/configs/dn_single_noobs_coord.json (the acceptance run).
void BM_SacUpdateReduced(benchmark::State& state) {
  run_updates(state, 5, 51, reduced_actor(), reduced_critic());
}
BENCHMARK(BM_SacUpdateReduced)->Unit(benchmark::kMillisecond)->MinTime(5.0);

// The same with torch's operator-by-operator layers (actor.fused, critic.fused false; the
// benchmarks without the suffix run the default, the fused layers).
models::DaActorOptions autograd(models::DaActorOptions o) {
  o.fused = false;
  return o;
}
models::DaCriticOptions autograd(models::DaCriticOptions o) {
  o.fused = false;
  return o;
}
void BM_SacUpdateReducedAutograd(benchmark::State& state) {
  run_updates(state, 5, 51, autograd(reduced_actor()), autograd(reduced_critic()));
}
BENCHMARK(BM_SacUpdateReducedAutograd)->Unit(benchmark::kMillisecond)->MinTime(5.0);
// The studies' networks (dn_small_60's: the reduced sizes without dropout), one process's batch.
models::DaActorOptions no_dropout(models::DaActorOptions o) {
  o.dropout = 0;
  return o;
}
models::DaCriticOptions no_dropout(models::DaCriticOptions o) {
  o.dropout = 0;
  return o;
}
void BM_SacUpdateRecipe(benchmark::State& state) {
  run_updates(state, 5, 51, no_dropout(reduced_actor()), no_dropout(reduced_critic()));
}
BENCHMARK(BM_SacUpdateRecipe)->Unit(benchmark::kMillisecond)->MinTime(5.0);
void BM_SacUpdateRecipeAutograd(benchmark::State& state) {
  run_updates(state, 5, 51, autograd(no_dropout(reduced_actor())),
              autograd(no_dropout(reduced_critic())));
}
BENCHMARK(BM_SacUpdateRecipeAutograd)->Unit(benchmark::kMillisecond)->MinTime(5.0);
void BM_SacUpdateAutograd(benchmark::State& state) {
  run_updates(state, 6, 298, autograd(models::DaActorOptions{}),
              autograd(models::DaCriticOptions{}));
}
BENCHMARK(BM_SacUpdateAutograd)->Unit(benchmark::kMillisecond)->MinTime(5.0);

void BM_Inference(benchmark::State& state) {
  set_threads();
  torch::manual_seed(0);
  const auto demos = random_demos(1);
  models::DaActor actor(spec(), models::DaActorOptions{});
  algos::DemoPolicy policy(actor);
  policy.set_demos({&demos[0]});
  core::MatrixRF obs = core::MatrixRF::Random(1, kS);
  policy.act(obs, true);  // encodes the demo once
  for (auto _ : state) benchmark::DoNotOptimize(policy.act(obs, true));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Inference)->Unit(benchmark::kMicrosecond);

void BM_InferenceAutograd(benchmark::State& state) {
  set_threads();
  torch::manual_seed(0);
  const auto demos = random_demos(1);
  models::DaActor actor(spec(), autograd(models::DaActorOptions{}));
  algos::DemoPolicy policy(actor);
  policy.set_demos({&demos[0]});
  core::MatrixRF obs = core::MatrixRF::Random(1, kS);
  policy.act(obs, true);
  for (auto _ : state) benchmark::DoNotOptimize(policy.act(obs, true));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_InferenceAutograd)->Unit(benchmark::kMicrosecond);

// Collection's shape in the maze studies: 8 envs under 5 demos, the recipe's networks.
void run_inference_recipe(benchmark::State& state, const models::DaActorOptions& options) {
  set_threads();
  torch::manual_seed(0);
  const auto demos = random_demos(5);
  models::DaActor actor(spec(), options);
  algos::DemoPolicy policy(actor);
  policy.set_demos(
      {&demos[0], &demos[1], &demos[2], &demos[3], &demos[4], &demos[0], &demos[1], &demos[2]});
  core::MatrixRF obs = core::MatrixRF::Random(8, kS);
  policy.act(obs, false);
  for (auto _ : state) benchmark::DoNotOptimize(policy.act(obs, false));
  state.SetItemsProcessed(state.iterations());
}
void BM_InferenceRecipe(benchmark::State& state) {
  run_inference_recipe(state, no_dropout(reduced_actor()));
}
BENCHMARK(BM_InferenceRecipe)->Unit(benchmark::kMicrosecond);
void BM_InferenceRecipeAutograd(benchmark::State& state) {
  run_inference_recipe(state, autograd(no_dropout(reduced_actor())));
}
BENCHMARK(BM_InferenceRecipeAutograd)->Unit(benchmark::kMicrosecond);

}  // namespace
