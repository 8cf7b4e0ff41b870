#pragma once
// Shared by the DA network tests: a small task (S 5, A 2, W 3), small DA sizes, and a batch of
// three demos of different lengths (padding) with seven samples in no particular order
// (grouping with empty slots).

#include <torch/torch.h>

#include <vector>

#include "models/da_networks.h"

namespace itorl::testing {

inline constexpr int64_t kS = 5, kA = 2, kW = 3;

inline models::ModelSpec da_spec() {
  models::ModelSpec s;
  s.observation_dim = kS;
  s.action_dim = kA;
  s.task_param_dim = kW;
  return s;
}

inline core::Demo random_demo(int T, float shift) {
  core::Demo d;
  d.observations = core::MatrixRF::Random(T + 1, kS).array() + shift;
  d.actions = core::MatrixRF::Random(T, kA);
  d.task.task_param = {shift, 0.5f, -0.5f};
  return d;
}

inline models::DaActorOptions small_actor() {
  models::DaActorOptions o;
  o.embed = 16;
  o.heads = 4;
  o.encoder_layers = 2;
  o.cross_layers = 2;
  o.feed_forward = 32;
  return o;
}

inline models::DaCriticOptions small_critic() {
  models::DaCriticOptions o;
  o.embed = 16;
  o.heads = 2;
  o.encoder_layers = 1;
  o.cross_layers = 2;
  o.feed_forward = 32;
  o.hidden = 32;
  return o;
}

struct DemoFixture {
  std::vector<core::Demo> demos{random_demo(6, 0.f), random_demo(4, 1.f), random_demo(9, -1.f)};
  std::vector<int64_t> index{2, 0, 1, 2, 2, 0, 1};
  models::DemoBatch batch() const {
    std::vector<const core::Demo*> p{&demos[0], &demos[1], &demos[2]};
    return models::make_demo_batch(p, index);
  }
  torch::Tensor obs = torch::randn({7, kS});
  torch::Tensor act = torch::rand({7, kA}) * 2 - 1;
  torch::Tensor policy_on_demo = torch::rand({3, 9, kA}) * 2 - 1;  // the actor on every state
};

}  // namespace itorl::testing
