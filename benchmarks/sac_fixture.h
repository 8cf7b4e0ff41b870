#pragma once
// The shapes of the SAC benchmarks (bench_sac.cpp) and the profile (profile_sac.cpp): state 10,
// action 2, demo length 40, ω 290 (the maze's), random demos and batches; torch runs on
// ITORL_THREADS threads (default 1).

#include <cstdlib>
#include <memory>
#include <vector>

#include "algos/sac.h"
#include "core/allocator.h"
#include "models/da_networks.h"

namespace itorl::bench {

inline constexpr int64_t kS = 10, kA = 2, kT = 40, kW = 290;

inline void set_threads() {
  core::keep_freed_memory();  // as the itorl executable does
  const char* env = std::getenv("ITORL_THREADS");
  torch::set_num_threads(env ? std::max(1, std::atoi(env)) : 1);
}

inline models::ModelSpec spec() {
  models::ModelSpec s;
  s.observation_dim = kS;
  s.action_dim = kA;
  s.task_param_dim = kW;
  return s;
}

inline std::vector<core::Demo> random_demos(int n) {
  std::vector<core::Demo> demos(static_cast<size_t>(n));
  for (auto& d : demos) {
    d.observations = core::MatrixRF::Random(kT + 1, kS);
    d.actions = core::MatrixRF::Random(kT, kA);
    d.task.task_param.assign(kW, 0.5f);
  }
  return demos;
}

inline algos::Batch random_batch(const std::vector<core::Demo>& demos, int64_t per_demo) {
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

inline std::unique_ptr<algos::SAC> make_sac(const models::DaActorOptions& actor_options,
                                            const models::DaCriticOptions& critic_options) {
  const auto s = spec();
  auto critics = [&] { return std::make_shared<models::DaCriticEnsemble>(s, critic_options, 2); };
  auto actor = std::make_shared<models::DaActor>(s, actor_options);
  auto c = critics(), t = critics();
  return std::make_unique<algos::SAC>(actor, c, t, kA, algos::SacOptions{});
}

/// The acceptance run's reduced sizes (benchmarks/configs/dn_single_noobs_coord.json), with the
/// options' default dropout (the run itself sets dropout 0).
inline models::DaActorOptions reduced_actor() {
  models::DaActorOptions actor;
  actor.embed = 64, actor.heads = 4, actor.encoder_layers = 2, actor.cross_layers = 3;
  actor.feed_forward = 128;
  return actor;
}
inline models::DaCriticOptions reduced_critic() {
  models::DaCriticOptions critic;
  critic.embed = 64, critic.heads = 4, critic.encoder_layers = 2, critic.cross_layers = 2;
  critic.feed_forward = 128;
  return critic;
}

}  // namespace itorl::bench
