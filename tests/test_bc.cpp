// algos::BC (TRANS-BC): behaviour cloning on expert transitions only.

#include <gtest/gtest.h>

#include "algos/bc.h"
#include "algos/replay.h"
#include "models/registry.h"

using namespace itorl;

namespace {

// Demos whose actions follow from the states (a = 0.8·tanh of the first two coordinates), so a
// policy can clone them.
std::vector<core::Demo> demos(int n, core::Rng& rng) {
  std::vector<core::Demo> out(static_cast<size_t>(n));
  for (auto& d : out) {
    const int T = 6 + static_cast<int>(rng.below(6));
    d.observations = core::MatrixRF(T + 1, 4);
    for (Eigen::Index i = 0; i < d.observations.size(); ++i)
      d.observations.data()[i] = static_cast<float>(rng.uniform(-1, 1));
    d.actions = core::MatrixRF(T, 2);
    for (int t = 0; t < T; ++t)
      for (int k = 0; k < 2; ++k) d.actions(t, k) = 0.8f * std::tanh(2 * d.observations(t, k));
    d.features = d.observations.leftCols(2);
    d.rewards.assign(static_cast<size_t>(T), 0.0);
    d.terminations.assign(static_cast<size_t>(T), false);
    d.truncations.assign(static_cast<size_t>(T), false);
    d.task.task_param = {0.f};
  }
  return out;
}

std::shared_ptr<models::Actor> actor() {
  models::ModelSpec spec;
  spec.observation_dim = 4;
  spec.action_dim = 2;
  spec.task_param_dim = 1;
  return models::Registry::global().make_actor("transformer", spec,
                                               {{"embed", 32},
                                                {"heads", 4},
                                                {"encoder_layers", 1},
                                                {"decoder_layers", 2},
                                                {"feed_forward", 64},
                                                {"dropout", 0.0}});
}

}  // namespace

TEST(BC, LossFallsOnAFixedSetOfDemos) {
  torch::manual_seed(0);
  torch::set_num_threads(1);
  core::Rng rng(3);
  const auto set = demos(10, rng);
  std::vector<const core::Demo*> ptrs;
  for (const auto& d : set) ptrs.push_back(&d);
  algos::ReplayBuffer replay(ptrs, {}, algos::ImitatorReward({}));
  algos::BcOptions options;
  options.lr = 1e-3;
  algos::BC bc(actor(), options);
  core::Rng fixed(99);
  const algos::Batch probe = replay.sample(100, fixed, /*expert_only=*/true);
  const double before = bc.loss(probe);
  for (int i = 0; i < 300; ++i) bc.update(replay.sample(50, rng, true));
  const double after = bc.loss(probe);
  EXPECT_EQ(bc.updates(), 300);
  EXPECT_LT(after, 0.3 * before) << "before " << before << " after " << after;
}

TEST(BC, ExpertOnlyBatchesHoldOnlyDemoTransitions) {
  core::Rng rng(5);
  const auto set = demos(4, rng);
  std::vector<const core::Demo*> ptrs;
  for (const auto& d : set) ptrs.push_back(&d);
  algos::ReplayBuffer replay(ptrs, {}, algos::ImitatorReward({}));
  // Agent transitions that break the demos' rule (action -0.9 whatever the state).
  const float obs[4] = {0.5f, 0.5f, 0.f, 0.f}, bad[2] = {-0.9f, -0.9f};
  for (int d = 0; d < 4; ++d)
    for (int k = 0; k < 50; ++k) replay.add(d, obs, bad, 0.f, obs, false);
  const auto mixed = replay.sample(40, rng);  // the SAC batch: 80 % agent transitions
  int agent = 0;
  for (int64_t i = 0; i < 40; ++i) agent += mixed.actions[i][0].item<float>() == -0.9f;
  EXPECT_GT(agent, 20);
  const auto b = replay.sample(40, rng, /*expert_only=*/true);
  ASSERT_EQ(b.observations.size(0), 40);
  for (int64_t i = 0; i < 40; ++i) {
    // Each sample is a transition of its own demo: its state is one of that demo's, and its
    // action the demo's action there.
    const float s0 = b.observations[i][0].item<float>(), a0 = b.actions[i][0].item<float>();
    EXPECT_NEAR(a0, 0.8f * std::tanh(2 * s0), 1e-5) << "sample " << i;
    const torch::Tensor states = b.demos.states[b.demos.index[i].item<int64_t>()];
    EXPECT_TRUE((states - b.observations[i]).abs().sum(-1).min().item<float>() < 1e-6)
        << "sample " << i << " is not a state of its demo";
  }
}

TEST(BC, SaveAndLoadRestoreTheActorAndCount) {
  torch::manual_seed(0);
  core::Rng rng(1);
  const auto set = demos(3, rng);
  std::vector<const core::Demo*> ptrs;
  for (const auto& d : set) ptrs.push_back(&d);
  algos::ReplayBuffer replay(ptrs, {}, algos::ImitatorReward({}));
  algos::BC a(actor(), {}), b(actor(), {});
  for (int i = 0; i < 3; ++i) a.update(replay.sample(20, rng, true));
  torch::serialize::OutputArchive out;
  a.save(out);
  std::stringstream buffer;
  out.save_to(buffer);
  torch::serialize::InputArchive in;
  in.load_from(buffer);
  b.load(in);
  EXPECT_EQ(b.updates(), 3);
  const auto probe = replay.sample(20, rng, true);
  EXPECT_DOUBLE_EQ(a.loss(probe), b.loss(probe));
}
