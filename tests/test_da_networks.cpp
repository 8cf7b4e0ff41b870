#include <gtest/gtest.h>

#include "models/da_networks.h"
#include "models/registry.h"

using namespace itorl;
using models::DemoBatch;

namespace {

constexpr int64_t S = 5, A = 2, W = 3;

models::ModelSpec spec() {
  models::ModelSpec s;
  s.observation_dim = S;
  s.action_dim = A;
  s.task_param_dim = W;
  return s;
}

core::Demo demo(int T, float shift) {
  core::Demo d;
  d.observations = core::MatrixRF::Random(T + 1, S).array() + shift;
  d.actions = core::MatrixRF::Random(T, A);
  d.task.task_param = {shift, 0.5f, -0.5f};
  return d;
}

models::DaActorOptions small_actor() {
  models::DaActorOptions o;
  o.embed = 16;
  o.heads = 4;
  o.encoder_layers = 2;
  o.cross_layers = 2;
  o.feed_forward = 32;
  return o;
}

models::DaCriticOptions small_critic() {
  models::DaCriticOptions o;
  o.embed = 16;
  o.heads = 2;
  o.encoder_layers = 1;
  o.cross_layers = 2;
  o.feed_forward = 32;
  o.hidden = 32;
  return o;
}

// Three demos of different lengths, 7 samples in no particular order.
struct Fixture {
  std::vector<core::Demo> demos{demo(6, 0.f), demo(4, 1.f), demo(9, -1.f)};
  std::vector<int64_t> index{2, 0, 1, 2, 2, 0, 1};
  DemoBatch batch() const {
    std::vector<const core::Demo*> p{&demos[0], &demos[1], &demos[2]};
    return models::make_demo_batch(p, index);
  }
  torch::Tensor obs = torch::randn({7, S});
  torch::Tensor act = torch::rand({7, A}) * 2 - 1;
};

}  // namespace

TEST(DemoBatch, PadsDemosAndGroupsSamples) {
  Fixture f;
  const DemoBatch b = f.batch();
  EXPECT_EQ(b.states.sizes(), (std::vector<int64_t>{3, 9, S}));
  EXPECT_EQ(b.actions.sizes(), (std::vector<int64_t>{3, 9, A}));
  EXPECT_EQ(b.padding.sum().item<int64_t>(), (9 - 6) + (9 - 4));
  EXPECT_TRUE(b.padding[1][4].item<bool>());
  EXPECT_FALSE(b.padding[1][3].item<bool>());
  EXPECT_EQ(b.group_size, 3);
  EXPECT_FALSE(b.contiguous);
  const torch::Tensor x = torch::arange(7).to(torch::kFloat).unsqueeze(1);
  const torch::Tensor g = b.group(x);  // (3, 3, 1)
  EXPECT_EQ(g.sizes(), (std::vector<int64_t>{3, 3, 1}));
  EXPECT_EQ(g[2][0][0].item<float>(), 0.f);  // sample 0 is demo 2's first
  EXPECT_EQ(g[0][1][0].item<float>(), 5.f);
  EXPECT_TRUE(torch::equal(b.ungroup(g), x));
}

TEST(DaActor, OutputShapesAndLogStdClamp) {
  Fixture f;
  torch::manual_seed(0);
  models::DaActor actor(spec(), small_actor());
  const DemoBatch b = f.batch();
  const auto out = actor.forward(f.obs, actor.encode(b), b);
  EXPECT_EQ(out.mean.sizes(), (std::vector<int64_t>{7, A}));
  EXPECT_LE(out.log_std.max().item<float>(), 2.f);
  EXPECT_GE(out.log_std.min().item<float>(), -20.f);
  const auto s = models::sample_policy(out, false);
  EXPECT_LE(s.action.abs().max().item<float>(), 1.f);
  EXPECT_EQ(s.log_prob.sizes(), (std::vector<int64_t>{7}));
}

TEST(DaActor, PaddingIsMasked) {
  // Changing what lies in the padded steps changes nothing.
  Fixture f;
  torch::manual_seed(0);
  models::DaActor actor(spec(), small_actor());
  actor.eval();
  DemoBatch b = f.batch();
  const auto before = actor.forward(f.obs, actor.encode(b), b).mean;
  b.states.masked_fill_(b.padding.unsqueeze(-1), 100.f);
  b.actions.masked_fill_(b.padding.unsqueeze(-1), -7.f);
  const auto after = actor.forward(f.obs, actor.encode(b), b).mean;
  EXPECT_TRUE(torch::allclose(before, after, 1e-5, 1e-6));
}

TEST(DaNetworks, DeduplicatedEqualsNaivePerSample) {
  Fixture f;
  torch::manual_seed(0);
  models::DaActor actor(spec(), small_actor());
  models::DaCritic critic(spec(), small_critic());
  actor.eval();
  critic.eval();
  const DemoBatch grouped = f.batch();
  const DemoBatch naive = models::per_sample(grouped);  // keys and values gathered per sample
  const auto a1 = actor.forward(f.obs, actor.encode(grouped), grouped);
  const auto a2 = actor.forward(f.obs, actor.encode(naive), naive);
  EXPECT_LT((a1.mean - a2.mean).abs().max().item<float>(), 1e-5);
  EXPECT_LT((a1.log_std - a2.log_std).abs().max().item<float>(), 1e-5);
  const auto pa = torch::rand({3, 9, A});
  const auto q1 = critic.forward(f.obs, f.act, critic.encode(grouped, pa), grouped);
  const auto q2 =
      critic.forward(f.obs, f.act, critic.encode(naive, pa.index_select(0, grouped.index)), naive);
  EXPECT_LT((q1 - q2).abs().max().item<float>(), 1e-5);
}

TEST(DaNetworks, EveryParameterReceivesGradient) {
  Fixture f;
  torch::manual_seed(0);
  models::DaActor actor(spec(), small_actor());
  models::DaCritic critic(spec(), small_critic());
  const DemoBatch b = f.batch();
  const auto out = actor.forward(f.obs, actor.encode(b), b);
  const auto pa = torch::rand({3, 9, A});
  const auto q = critic.forward(f.obs, f.act, critic.encode(b, pa), b);
  (out.mean.sum() + out.log_std.sum() + q.sum()).backward();
  for (const auto& p : actor.named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << "actor " << p.key();
    EXPECT_GT(p.value().grad().abs().sum().item<float>(), 0.f) << "actor " << p.key();
  }
  for (const auto& p : critic.named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << "critic " << p.key();
    EXPECT_GT(p.value().grad().abs().sum().item<float>(), 0.f) << "critic " << p.key();
  }
}

TEST(DaNetworks, HeadsMustDivideTheEmbedding) {
  auto o = small_actor();
  o.heads = 3;
  EXPECT_THROW(models::DaActor(spec(), o), std::exception);
}

TEST(Registry, BuildsByNameAndListsKnownNames) {
  auto& r = models::Registry::global();
  auto actor = r.make_actor("da", spec(), {{"embed", 16}, {"heads", 2}, {"cross_layers", 1}});
  EXPECT_GT(models::parameter_count(*actor), 0);
  try {
    r.make_actor("nope", spec(), {});
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("da"), std::string::npos);
  }
}

TEST(SamplePolicy, LogProbMatchesTheSquashedGaussian) {
  // One dimension, mean 0.3, std 0.5: compare with the density of tanh(u) computed by hand.
  models::PolicyOutput p{torch::full({20000, 1}, 0.3), torch::full({20000, 1}, std::log(0.5))};
  torch::manual_seed(1);
  const auto s = models::sample_policy(p, false);
  const auto a = s.action.squeeze(1).to(torch::kDouble);
  const auto u = torch::atanh(a.clamp(-1 + 1e-7, 1 - 1e-7));
  const auto expected = -0.5 * ((u - 0.3) / 0.5).pow(2) - std::log(0.5) - 0.5 * std::log(2 * M_PI) -
                        torch::log1p(-a.pow(2));
  EXPECT_LT((s.log_prob.to(torch::kDouble) - expected).abs().max().item<double>(), 1e-2);
}
