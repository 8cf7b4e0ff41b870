#include <gtest/gtest.h>

#include "da_fixture.h"
#include "models/da_networks.h"
#include "models/registry.h"

using namespace itorl;
using models::DemoBatch;

namespace {

using itorl::testing::small_actor;
using itorl::testing::small_critic;
constexpr int64_t S = itorl::testing::kS, A = itorl::testing::kA;
models::ModelSpec spec() { return itorl::testing::da_spec(); }
using Fixture = itorl::testing::DemoFixture;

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
