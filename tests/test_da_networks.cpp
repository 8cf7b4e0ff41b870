#include <gtest/gtest.h>

#include "algos/run_networks.h"
#include "core/error.h"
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

TEST(DemoBatch, WithFeaturesJoinsEachDemoStatesFeaturesAsMoreColumns) {
  Fixture f;
  for (size_t i = 0; i < f.demos.size(); ++i) {
    auto& d = f.demos[i];
    d.features = core::MatrixRF::Random(d.observations.rows(), 2);
  }
  const DemoBatch b = f.batch();
  ASSERT_EQ(b.features.sizes(), (std::vector<int64_t>{3, 9, 2}));
  const DemoBatch p = b.with_features();
  ASSERT_EQ(p.states.sizes(), (std::vector<int64_t>{3, 9, S + 2}));
  EXPECT_TRUE(torch::equal(p.states.narrow(2, 0, S), b.states));
  EXPECT_EQ(p.states[1][3][S + 1].item<float>(), f.demos[1].features(3, 1));
  EXPECT_EQ(p.states[1][4][S].item<float>(), 0.f);  // padded
  EXPECT_TRUE(torch::equal(p.index, b.index));
  // A demo whose features are not as wide as the first demo's is refused.
  f.demos[2].features = core::MatrixRF::Zero(f.demos[2].observations.rows(), 3);
  EXPECT_THROW(f.batch(), core::Error);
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

// An architecture's run sizes: what each preset sets, {} for a preset it has none for, and a
// size that names an option it lacks or a value outside its interval refused at registration.
TEST(Registry, SizesAreSubsetsOfTheOptionsCheckedWhenRegistered) {
  auto& r = models::Registry::global();
  EXPECT_EQ(r.actor_size("da", "tiny").at("embed"), 32);
  EXPECT_EQ(r.actor_size("da", "small").at("cross_layers"), 3);
  EXPECT_EQ(r.critic_size("da", "small").at("cross_layers"), 2);
  EXPECT_TRUE(r.actor_size("da", "paper").empty());
  for (const auto& name : r.actor_names())  // every built-in size builds on a real spec
    for (const char* preset : {"small", "tiny"})
      EXPECT_GT(models::parameter_count(*r.make_actor(name, spec(), r.actor_size(name, preset))), 0)
          << name << " " << preset;
  models::Registry mine;
  const auto make = [](const models::ModelSpec& s, const nlohmann::json& o) {
    return models::Registry::global().make_actor("da", s, o);
  };
  try {
    mine.add_actor("x", make, {{"embed", 8}}, {{"tiny", {{"embd", 4}}}});
    FAIL() << "an unknown option in a size was accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(e.message().find("size 'tiny' sets 'embd'"), std::string::npos) << e.what();
  }
  try {
    mine.add_actor("y", make, {{"embed", 8}}, {{"tiny", {{"embed", 0}}}});
    FAIL() << "a size outside its interval was accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(e.message().find("size 'tiny'"), std::string::npos) << e.what();
    EXPECT_NE(e.message().find("embed"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(mine.actor_names().empty()) << "a refused architecture is not registered";
  mine.add_actor("z", make, {{"embed", 8}});  // sizes are optional
  EXPECT_TRUE(mine.actor_size("z", "tiny").empty());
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

// With one demo step the attention weight is 1 whatever the keys say, so the demo's state reaches
// the output only through the values: it does with actor.values "state_action" (the public
// reference) and not with "action" (the paper's text).
TEST(DaActor, StateActionValuesCarryTheDemosStateActionValuesDoNot) {
  for (const std::string values : {"action", "state_action"}) {
    core::Demo d = itorl::testing::random_demo(1, 0.f);
    std::vector<const core::Demo*> demos{&d};
    const std::vector<int64_t> index{0, 0, 0};
    models::DaActorOptions o = small_actor();
    o.values = values;
    torch::manual_seed(0);
    models::DaActor actor(spec(), o);
    actor.eval();
    const torch::Tensor obs = torch::randn({3, S});
    const DemoBatch b = models::make_demo_batch(demos, index);
    const torch::Tensor before = actor.forward(obs, actor.encode(b), b).mean;
    d.observations.row(0).array() += 1.5f;
    const DemoBatch moved = models::make_demo_batch(demos, index);
    const torch::Tensor after = actor.forward(obs, actor.encode(moved), moved).mean;
    const float change = (after - before).abs().max().item<float>();
    if (values == "action")
      EXPECT_LT(change, 1e-6f) << "the values read only the demo's actions";
    else
      EXPECT_GT(change, 1e-3f) << "the values read the demo's states";
  }
}

TEST(DaActor, AnUnknownValuesChoiceIsRefusedNamingTheKey) {
  models::DaActorOptions o = small_actor();
  o.values = "state";
  try {
    models::DaActor actor(spec(), o);
    FAIL() << "accepted values \"state\"";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "values");
    EXPECT_NE(std::string(e.what()).find("state_action"), std::string::npos) << e.what();
  }
}

// normalize.std_floor: an absolute floor (the maze's world units) or one relative to the median
// std of the observation's dimensions (the robot domains: metres and radians); the networks'
// normaliser divides by the spec's std, with no floor of its own.
TEST(Normalize, TheStdFloorIsAbsoluteOrFollowsTheMedianStd) {
  core::DemoSet set;
  set.spec.observation_dim = 3;
  set.spec.action_dim = 1;
  core::Demo d;
  d.observations = core::MatrixRF(5, 3);
  // Dimension stds 0.02, 0.01 and 0 (constant).
  d.observations << 0.02f, 0.01f, 1.f, -0.02f, -0.01f, 1.f, 0.02f, 0.01f, 1.f, -0.02f, -0.01f, 1.f,
      0.f, 0.f, 1.f;
  d.actions = core::MatrixRF::Zero(4, 1);
  set.demos = {d};
  const auto stds = [&](algos::NormalizeOptions o) {
    return algos::model_spec(set, o).observation_std;
  };
  const double sd0 = std::sqrt(4 * 0.0004 / 5.0), sd1 = std::sqrt(4 * 0.0001 / 5.0);
  const auto absolute = stds({0.1, false});
  for (float s : absolute) EXPECT_FLOAT_EQ(s, 0.1f);
  const auto relative = stds({0.1, true});
  EXPECT_NEAR(relative[0], sd0, 1e-6);
  EXPECT_NEAR(relative[1], sd1, 1e-6);
  EXPECT_NEAR(relative[2], 0.1 * sd1, 1e-7);  // the median std is dimension 1's
  // The normaliser uses the spec's std as it is.
  models::ModelSpec spec = algos::model_spec(set, algos::NormalizeOptions{0.1, true});
  spec.observation_mean = {0, 0, 0};
  models::Normalizer n(spec);
  const torch::Tensor x = torch::tensor({0.01f, 0.01f, 0.01f});
  const torch::Tensor y = n.forward(x);
  EXPECT_NEAR(y[0].item<float>(), 0.01 / sd0, 1e-3);
  EXPECT_NEAR(y[2].item<float>(), 0.01 / (0.1 * sd1), 1e-2);
  // A floor that means nothing is refused naming its key.
  try {
    algos::model_spec(set, algos::NormalizeOptions{0.0, true});
    FAIL();
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "normalize.std_floor");
  }
}
