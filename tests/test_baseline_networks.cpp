// The baselines' networks ("transformer", "gru"): shapes, masking, the deduplicated path,
// gradients, and the same-budget rule (every method within 10 % of DAAC's parameter count).

#include <gtest/gtest.h>

#include <fstream>

#include "algos/methods.h"
#include "core/error.h"
#include "models/baseline_networks.h"
#include "models/registry.h"

using namespace itorl;

namespace {

constexpr int64_t A = 2;

models::ModelSpec spec(int64_t S, int64_t W) {
  models::ModelSpec s;
  s.observation_dim = S;
  s.action_dim = A;
  s.task_param_dim = W;
  return s;
}

core::Demo demo(int T, float shift, int64_t S) {
  core::Demo d;
  d.observations = core::MatrixRF::Random(T + 1, S).array() + shift;
  d.actions = core::MatrixRF::Random(T, A);
  d.task.task_param = {shift, 0.5f, -0.5f};
  return d;
}

// Small sizes for the behaviour tests (`critic`: the transformer critic's output MLP too; an
// architecture refuses options it does not have).
nlohmann::json small(const std::string& arch, bool critic = false) {
  if (arch == "transformer") {
    nlohmann::json o = {{"embed", 16},         {"heads", 2},         {"encoder_layers", 2},
                        {"decoder_layers", 2}, {"feed_forward", 32}, {"dropout", 0.0}};
    if (critic) o["hidden"] = 32;
    return o;
  }
  return {{"embed", 16}, {"hidden", 24}, {"layers", 2}, {"mlp", 32}, {"mlp_layers", 2}};
}

struct Fixture {
  static constexpr int64_t S = 5;
  std::vector<core::Demo> demos{demo(6, 0.f, S), demo(4, 1.f, S), demo(9, -1.f, S)};
  std::vector<int64_t> index{2, 0, 1, 2, 2, 0, 1};
  models::DemoBatch batch() const {
    return models::make_demo_batch({&demos[0], &demos[1], &demos[2]}, index);
  }
  torch::Tensor obs = torch::randn({7, S});
  torch::Tensor act = torch::rand({7, A}) * 2 - 1;
};

class Baseline : public ::testing::TestWithParam<std::string> {};

}  // namespace

TEST_P(Baseline, ActorAndCriticGiveOneOutputPerSample) {
  torch::manual_seed(0);
  Fixture f;
  const auto& r = models::Registry::global();
  auto actor = r.make_actor(GetParam(), spec(Fixture::S, 3), small(GetParam()));
  auto critic = r.make_critic(GetParam(), spec(Fixture::S, 3), small(GetParam(), true));
  const auto b = f.batch();
  const auto out = actor->forward(f.obs, actor->encode(b), b);
  EXPECT_EQ(out.mean.sizes(), (std::vector<int64_t>{7, A}));
  EXPECT_LE(out.log_std.max().item<float>(), 2.f);
  const auto q = critic->forward(f.obs, f.act, critic->encode(b, torch::zeros({3, 9, A})), b);
  EXPECT_EQ(q.sizes(), (std::vector<int64_t>{7}));
  EXPECT_TRUE(torch::isfinite(q).all().item<bool>());
}

TEST_P(Baseline, PaddedDemoStepsDoNotChangeTheOutput) {
  torch::manual_seed(0);
  Fixture f;
  auto actor =
      models::Registry::global().make_actor(GetParam(), spec(Fixture::S, 3), small(GetParam()));
  actor->eval();
  auto b = f.batch();
  const auto before = actor->forward(f.obs, actor->encode(b), b).mean;
  // Demo 1 has 4 steps of 9: garbage in its padding must not matter.
  b.states.index_put_({1, torch::indexing::Slice(4, 9)}, 1e3);
  b.actions.index_put_({1, torch::indexing::Slice(4, 9)}, -7.0);
  const auto after = actor->forward(f.obs, actor->encode(b), b).mean;
  EXPECT_TRUE(torch::allclose(before, after, 1e-5, 1e-5));
}

TEST_P(Baseline, GroupedPathEqualsPerSamplePath) {
  torch::manual_seed(0);
  Fixture f;
  auto actor =
      models::Registry::global().make_actor(GetParam(), spec(Fixture::S, 3), small(GetParam()));
  actor->eval();
  const auto b = f.batch();
  const auto naive = models::per_sample(b);
  const auto grouped = actor->forward(f.obs, actor->encode(b), b).mean;
  const auto per_sample = actor->forward(f.obs, actor->encode(naive), naive).mean;
  EXPECT_TRUE(torch::allclose(grouped, per_sample, 1e-5, 1e-5));
}

TEST_P(Baseline, EveryParameterReceivesGradient) {
  torch::manual_seed(0);
  Fixture f;
  const auto& r = models::Registry::global();
  auto actor = r.make_actor(GetParam(), spec(Fixture::S, 3), small(GetParam()));
  auto critic = r.make_critic(GetParam(), spec(Fixture::S, 3), small(GetParam(), true));
  const auto b = f.batch();
  const auto out = actor->forward(f.obs, actor->encode(b), b);
  (out.mean.sum() + out.log_std.sum()).backward();
  critic->forward(f.obs, f.act, critic->encode(b, torch::randn({3, 9, A})), b).sum().backward();
  for (auto* m : {static_cast<torch::nn::Module*>(actor.get()),
                  static_cast<torch::nn::Module*>(critic.get())})
    for (const auto& p : m->named_parameters()) {
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
    }
}

INSTANTIATE_TEST_SUITE_P(Architectures, Baseline, ::testing::Values("transformer", "gru"));

// Paper Sec. 5.2: "the same parameter quantity". At the maze's dimensions (S = 10 with
// coordinates, 8 without; A = 2; W = 290) every method's default actor and critic are within
// 10 % of DAAC's.
TEST(Budget, EveryMethodIsWithinTenPercentOfDaac) {
  const auto& r = models::Registry::global();
  for (int64_t S : {10, 8}) {
    const auto sp = spec(S, 290);
    const double actor_budget =
        static_cast<double>(models::parameter_count(*r.make_actor("da", sp, {})));
    const double critic_budget =
        static_cast<double>(models::parameter_count(*r.make_critic("da", sp, {})));
    for (const auto& m : algos::methods()) {
      if (m.name == "sac") continue;  // plain SAC reads no demo: it is no comparison method
      if (m.actor.empty()) continue;  // track: no networks
      const double a = static_cast<double>(models::parameter_count(*r.make_actor(m.actor, sp, {})));
      EXPECT_NEAR(a / actor_budget, 1.0, 0.10)
          << m.name << " actor " << a << " vs " << actor_budget << " (S " << S << ")";
      if (m.critic.empty()) continue;  // BC
      const double c =
          static_cast<double>(models::parameter_count(*r.make_critic(m.critic, sp, {})));
      EXPECT_NEAR(c / critic_budget, 1.0, 0.10)
          << m.name << " critic " << c << " vs " << critic_budget << " (S " << S << ")";
    }
  }
}

// benchmarks/studies/dn_small.json compares the methods at reduced sizes: the same rule holds
// there (the maze with coordinates, S = 10).
TEST(Budget, DnSmallSuiteKeepsEveryMethodWithinTenPercentOfDaac) {
  std::ifstream in(std::string(ITORL_SOURCE_DIR) + "/benchmarks/studies/dn_small.json");
  ASSERT_TRUE(in.good());
  const nlohmann::json suite = nlohmann::json::parse(in);
  const auto& r = models::Registry::global();
  const auto sp = spec(10, 290);
  auto count = [&](const std::string& m, const char* section) -> double {
    const auto& method = algos::method(m);
    const std::string arch = section == std::string("actor") ? method.actor : method.critic;
    const nlohmann::json options =
        suite["method_config"][m].value(section, nlohmann::json::object());
    if (section == std::string("actor"))
      return static_cast<double>(models::parameter_count(*r.make_actor(arch, sp, options)));
    return static_cast<double>(models::parameter_count(*r.make_critic(arch, sp, options)));
  };
  const double actor = count("daac", "actor"), critic = count("daac", "critic");
  for (const auto& m : suite["methods"]) {
    const std::string name = m.get<std::string>();
    if (algos::method(name).actor.empty()) continue;  // track: no networks
    EXPECT_NEAR(count(name, "actor") / actor, 1.0, 0.10) << name;
    if (!algos::method(name).critic.empty()) {
      EXPECT_NEAR(count(name, "critic") / critic, 1.0, 0.10) << name;
    }
  }
}

TEST(Methods, UnknownMethodListsTheKnownOnes) {
  try {
    algos::method("dacc");
    FAIL() << "no error";
  } catch (const itorl::core::Error& e) {
    EXPECT_EQ(e.field(), "method");
    EXPECT_NE(std::string(e.what()).find("daac_no_clip"), std::string::npos) << e.what();
  }
  EXPECT_EQ(algos::method("trans_bc").algorithm, "bc");
  EXPECT_EQ(algos::method("cbmrl").actor, "gru");
}
