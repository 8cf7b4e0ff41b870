#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "algos/sac.h"
#include "core/error.h"
#include "da_fixture.h"
#include "models/da_networks.h"

using namespace itorl;

// A one-step task per demo: reward 1 - ‖a - a*‖² with a* the demo's own first action, the
// episode ending at once. SAC with DA networks must learn to read a* off the demo.
TEST(SAC, LearnsToCopyTheDemoActionQuickly) {
  torch::manual_seed(0);
  torch::set_num_threads(1);
  models::ModelSpec spec;
  spec.observation_dim = 3;
  spec.action_dim = 2;
  spec.task_param_dim = 1;
  models::DaActorOptions ao;
  ao.embed = 32;
  ao.heads = 2;
  ao.encoder_layers = 1;
  ao.cross_layers = 1;
  ao.feed_forward = 64;
  ao.dropout = 0;
  models::DaCriticOptions co;
  co.embed = 32;
  co.heads = 2;
  co.encoder_layers = 1;
  co.cross_layers = 1;
  co.feed_forward = 64;
  co.hidden = 64;
  co.dropout = 0;
  auto critics = [&] { return std::make_shared<models::DaCriticEnsemble>(spec, co, 2); };
  algos::SacOptions so;
  so.actor_lr = so.critic_lr = so.alpha_lr = 3e-3;
  so.initial_alpha = 0.01;
  auto actor = std::make_shared<models::DaActor>(spec, ao);
  auto c = critics(), t = critics();  // a fixed order of draws
  algos::SAC sac(actor, c, t, 2, so);

  core::Rng rng(4);
  std::vector<core::Demo> demos(8);
  for (auto& d : demos) {
    d.observations = core::MatrixRF::Zero(3, 3);
    d.actions = core::MatrixRF::Zero(2, 2);
    const float ax = static_cast<float>(rng.uniform(-0.8, 0.8)),
                ay = static_cast<float>(rng.uniform(-0.8, 0.8));
    d.actions.row(0) << ax, ay;
    d.actions.row(1) << ax, ay;
    d.observations.col(0).setConstant(ax);  // the state shows the target too, as a key to match
    d.observations.col(1).setConstant(ay);
    d.task.task_param = {0.f};
  }
  auto error = [&](std::vector<int64_t> which) {
    std::vector<const core::Demo*> p;
    for (auto i : which) p.push_back(&demos[static_cast<size_t>(i)]);
    std::vector<int64_t> index(which.size());
    std::iota(index.begin(), index.end(), 0);
    const auto b = models::make_demo_batch(p, index);
    torch::NoGradGuard ng;
    actor->eval();
    const auto out = actor->forward(b.states.select(1, 0), actor->encode(b), b);
    return (torch::tanh(out.mean) - b.actions.select(1, 0)).pow(2).sum(1).mean().item<double>();
  };
  const double before = error({0, 1, 2, 3, 4, 5, 6, 7});
  for (int step = 0; step < 300; ++step) {
    std::vector<const core::Demo*> p;
    std::vector<int64_t> index;
    for (int k = 0; k < 4; ++k) {
      p.push_back(&demos[static_cast<size_t>(rng.below(8))]);
      for (int j = 0; j < 16; ++j) index.push_back(k);
    }
    algos::Batch b;
    b.demos = models::make_demo_batch(p, index);
    b.observations = b.demos.states.select(1, 0).index_select(0, b.demos.index);
    b.next_observations = b.observations;
    b.actions = torch::rand({64, 2}) * 2 - 1;
    const auto target = b.demos.actions.select(1, 0).index_select(0, b.demos.index);
    b.rewards = 1 - (b.actions - target).pow(2).sum(1);
    b.terminated = torch::ones({64});
    sac.update(b);
  }
  const double after = error({0, 1, 2, 3, 4, 5, 6, 7});
  EXPECT_LT(after, 0.05) << "before " << before;
  EXPECT_LT(after, before / 4);
  EXPECT_EQ(sac.updates(), 300);
}

// critic.privileged: the critics see the features beside the visited and the demo states, the
// actor does not. Two batches alike but for their features give the critics different losses
// and the actor the same output; without the flag the features change nothing.
TEST(SAC, APrivilegedCriticSeesTheFeaturesAndTheActorDoesNot) {
  constexpr int64_t S = 3, A = 2, F = 2, B = 8;
  std::vector<core::Demo> demos(2);
  core::Rng rng(5);
  for (auto& d : demos) {
    d.observations = core::MatrixRF::Random(4, S);
    d.actions = core::MatrixRF::Random(3, A) * 0.5f;
    d.features = core::MatrixRF::Random(4, F);
    d.task.task_param = {0.f};
  }
  const std::vector<const core::Demo*> p{&demos[0], &demos[1]};
  auto batch = [&](float shift) {
    algos::Batch b;
    b.demos = models::make_demo_batch(p, {0, 0, 0, 0, 1, 1, 1, 1});
    torch::manual_seed(9);
    b.observations = torch::randn({B, S});
    b.next_observations = torch::randn({B, S});
    b.actions = torch::rand({B, A}) - 0.5;
    b.rewards = torch::randn({B});
    b.terminated = torch::zeros({B});
    b.features = torch::randn({B, F}) + shift;
    b.next_features = torch::randn({B, F}) + shift;
    b.noise = torch::randn({2, B, A});
    return b;
  };
  models::DaActorOptions ao = itorl::testing::small_actor();
  models::DaCriticOptions co = itorl::testing::small_critic();
  ao.dropout = co.dropout = 0;  // the two passes alike but for what they see
  for (const bool privileged : {false, true}) {
    models::ModelSpec spec;
    spec.observation_dim = S;
    spec.action_dim = A;
    spec.task_param_dim = 1;
    models::ModelSpec cspec = spec;
    if (privileged) cspec.observation_dim += F;
    torch::manual_seed(1);
    auto actor = std::make_shared<models::DaActor>(spec, ao);
    auto c = std::make_shared<models::DaCriticEnsemble>(cspec, co, 2);
    auto t = std::make_shared<models::DaCriticEnsemble>(cspec, co, 2);
    algos::SAC sac(actor, c, t, A, {}, {}, privileged);
    EXPECT_EQ(sac.privileged_critic(), privileged);
    const auto x = sac.compute_gradients(batch(0.f));
    const auto y = sac.compute_gradients(batch(3.f));
    if (privileged) {
      EXPECT_GT(std::abs(x.at("critic_loss") - y.at("critic_loss")), 1e-6) << "features unseen";
      // The demos' features enter too: the same batch with the demo features moved.
      auto moved = batch(0.f);
      moved.demos.features = moved.demos.features + 2;
      EXPECT_NE(sac.compute_gradients(moved).at("critic_loss"), x.at("critic_loss"));
      auto missing = batch(0.f);
      missing.features = torch::Tensor();
      EXPECT_THROW(sac.compute_gradients(missing), core::Error);
    } else {
      EXPECT_EQ(x.at("critic_loss"), y.at("critic_loss"));
    }
    EXPECT_EQ(x.at("entropy"), y.at("entropy")) << "the actor never sees the features";
  }
}
