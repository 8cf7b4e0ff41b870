// SAC and inference benchmarks at the paper's network sizes (actor 128-d, 3 encoder and 6
// cross-attention layers, 64 heads; critics 128-d, 4 + 4, 16 heads), state 10, action 2,
// demo length 40. torch runs on ITORL_THREADS threads (default 1).
//
//   SacUpdate:           the public reference's default shapes: 6 demos × 298 samples
//                        (256 transitions + 42 demo transitions each, 1788 rows), one update.
//   SacUpdatePaperBatch: the paper's batch: 256 over 5 demos (20 % of them demo transitions).
//   SacUpdateReduced:    the paper's batch with the acceptance run's reduced networks.
//   Inference:           one action for one state, the demo already encoded.

#include <benchmark/benchmark.h>

#include <cstdlib>

#include "algos/policy.h"
#include "algos/sac.h"
#include "models/da_networks.h"

namespace {
using namespace itorl;

constexpr int64_t kS = 10, kA = 2, kT = 40, kW = 290;

void set_threads() {
  const char* env = std::getenv("ITORL_THREADS");
  torch::set_num_threads(env ? std::max(1, std::atoi(env)) : 1);
}

models::ModelSpec spec() {
  models::ModelSpec s;
  s.observation_dim = kS;
  s.action_dim = kA;
  s.task_param_dim = kW;
  return s;
}

std::vector<core::Demo> random_demos(int n) {
  std::vector<core::Demo> demos(static_cast<size_t>(n));
  for (auto& d : demos) {
    d.observations = core::MatrixRF::Random(kT + 1, kS);
    d.actions = core::MatrixRF::Random(kT, kA);
    d.task.task_param.assign(kW, 0.5f);
  }
  return demos;
}

algos::Batch random_batch(const std::vector<core::Demo>& demos, int64_t per_demo) {
  std::vector<const core::Demo*> ptrs;
  std::vector<int64_t> index;
  for (size_t i = 0; i < demos.size(); ++i) {
    ptrs.push_back(&demos[i]);
    for (int64_t j = 0; j < per_demo; ++j) index.push_back(static_cast<int64_t>(i));
  }
  const int64_t B = static_cast<int64_t>(index.size());
  algos::Batch b;
  b.demos = models::make_demo_batch(ptrs, index);
  b.observations = torch::randn({B, kS});
  b.next_observations = torch::randn({B, kS});
  b.actions = torch::rand({B, kA}) * 2 - 1;
  b.rewards = torch::randn({B});
  b.terminated = torch::zeros({B});
  return b;
}

std::unique_ptr<algos::SAC> make_sac(const models::DaActorOptions& actor_options,
                                     const models::DaCriticOptions& critic_options) {
  const auto s = spec();
  auto critic = [&] { return std::make_shared<models::DaCritic>(s, critic_options); };
  return std::make_unique<algos::SAC>(std::make_shared<models::DaActor>(s, actor_options), critic(),
                                      critic(), critic(), critic(), kA, algos::SacOptions{});
}

void run_updates(benchmark::State& state, int demos, int64_t per_demo,
                 const models::DaActorOptions& actor_options = {},
                 const models::DaCriticOptions& critic_options = {}) {
  set_threads();
  torch::manual_seed(0);
  const auto d = random_demos(demos);
  const auto batch = random_batch(d, per_demo);
  auto sac = make_sac(actor_options, critic_options);
  sac->update(batch);  // warm-up: allocations, OpenBLAS buffers
  for (auto _ : state) benchmark::DoNotOptimize(sac->update(batch));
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
  models::DaActorOptions actor;
  actor.embed = 64, actor.heads = 4, actor.encoder_layers = 2, actor.cross_layers = 3;
  actor.feed_forward = 128;
  models::DaCriticOptions critic;
  critic.embed = 64, critic.heads = 4, critic.encoder_layers = 2, critic.cross_layers = 2;
  critic.feed_forward = 128;
  run_updates(state, 5, 51, actor, critic);
}
BENCHMARK(BM_SacUpdateReduced)->Unit(benchmark::kMillisecond)->MinTime(5.0);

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

}  // namespace
