#include <gtest/gtest.h>

#include <sstream>

#include "algos/sac.h"
#include "core/error.h"
#include "da_fixture.h"
#include "models/da_networks.h"
#include "models/registry.h"

// Critic ensembles: the stacked DA ensemble computes what separate DaCritics with the same
// weights compute (Q values and every gradient, within 1e-5), the registry builds either kind,
// SAC trains alike on both, and checkpoints with separate twin critics (itorl < 0.3) load.

using namespace itorl;
using models::DemoBatch;

namespace {

constexpr int64_t A = itorl::testing::kA;
using Fixture = itorl::testing::DemoFixture;

// With a normaliser that is not the identity: the members share it.
models::ModelSpec spec() {
  models::ModelSpec s = itorl::testing::da_spec();
  s.observation_mean = {0.1f, -0.2f, 0.f, 0.3f, 0.f};
  s.observation_std = {1.f, 2.f, 0.5f, 1.f, 3.f};
  return s;
}

// Without dropout (the comparisons need deterministic passes), two encoder blocks.
models::DaCriticOptions small_critic() {
  models::DaCriticOptions o = itorl::testing::small_critic();
  o.encoder_layers = 2;
  o.dropout = 0;
  return o;
}

float max_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<float>();
}

}  // namespace

// In both critic layouts (critic.layout: the paper's, the public reference's).
TEST(CriticEnsemble, StackedDaComputesWhatSeparateCriticsComputeWithTheirGradients) {
  for (const std::string layout : {"paper", "reference"}) {
    SCOPED_TRACE(layout);
    models::DaCriticOptions o = small_critic();
    o.layout = layout;
    torch::manual_seed(0);
    Fixture f;
    const DemoBatch b = f.batch();
    std::vector<std::shared_ptr<models::DaCritic>> singles{
        std::make_shared<models::DaCritic>(spec(), o),
        std::make_shared<models::DaCritic>(spec(), o)};
    models::DaCriticEnsemble ensemble(spec(), o, 2);
    for (int64_t i = 0; i < 2; ++i) ensemble.load_member(i, *singles[static_cast<size_t>(i)]);

    // Actions that need a gradient: the actor-loss path Q(s, π(s)).
    const torch::Tensor base = torch::rand({7, A}) * 2 - 1;
    const torch::Tensor act_e = base.clone().requires_grad_(true);
    const torch::Tensor act_s = base.clone().requires_grad_(true);
    const torch::Tensor weights = torch::randn({2, 7});  // a different loss weight per output

    const torch::Tensor q = ensemble.forward(f.obs, act_e, ensemble.encode(b, f.policy_on_demo), b);
    ASSERT_EQ(q.sizes(), (std::vector<int64_t>{2, 7}));
    (q * weights).sum().backward();
    torch::Tensor loss_s = torch::zeros({});
    for (int64_t i = 0; i < 2; ++i) {
      auto& c = *singles[static_cast<size_t>(i)];
      const torch::Tensor qi = c.forward(f.obs, act_s, c.encode(b, f.policy_on_demo), b);
      EXPECT_LT(max_diff(q[i], qi), 1e-5) << "member " << i;
      loss_s = loss_s + (qi * weights[i]).sum();
    }
    loss_s.backward();
    EXPECT_LT(max_diff(act_e.grad(), act_s.grad()), 1e-5);

    const auto stacked = ensemble.named_parameters(true);
    int compared = 0;
    for (int64_t i = 0; i < 2; ++i)
      for (const auto& p : singles[static_cast<size_t>(i)]->named_parameters(true)) {
        const torch::Tensor* s = stacked.find(p.key());
        ASSERT_NE(s, nullptr) << p.key();
        ASSERT_TRUE(s->grad().defined()) << p.key();
        EXPECT_GT(p.value().grad().abs().sum().item<float>(), 0.f) << p.key();
        EXPECT_LT(max_diff(s->grad()[i], p.value().grad()), 1e-5)
            << "member " << i << " " << p.key();
        ++compared;
      }
    EXPECT_EQ(compared, 2 * static_cast<int>(singles[0]->parameters().size()));
    EXPECT_EQ(ensemble.parameters().size(), singles[0]->parameters().size());
  }
}

// The reference's layout: no query encoder (the keys' encoder serves the visited state),
// self-attention blocks over the value tokens; another name is refused naming the key.
TEST(CriticEnsemble, TheReferenceLayoutSharesTheStateEncoderAndAttendsOverTheValues) {
  models::DaCriticOptions o = small_critic();
  o.layout = "reference";
  const models::DaCritic reference(spec(), o);
  const models::DaCritic paper(spec(), small_critic());
  const auto has = [](const models::DaCritic& c, const std::string& prefix) {
    for (const auto& p : c.named_parameters(true))
      if (p.key().rfind(prefix, 0) == 0) return true;
    return false;
  };
  EXPECT_TRUE(has(paper, "query_encoder."));
  EXPECT_FALSE(has(paper, "value_attention"));
  EXPECT_FALSE(has(reference, "query_encoder."));
  EXPECT_TRUE(has(reference, "value_attention0."));
  o.layout = "sideways";
  try {
    models::DaCritic bad(spec(), o);
    FAIL() << "an unknown layout was accepted";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "layout");
  }
  EXPECT_THROW(models::DaCriticEnsemble(spec(), o, 2), core::Error);
}

TEST(CriticEnsemble, MembersStoreAndLoadBackExactly) {
  torch::manual_seed(1);
  models::DaCriticEnsemble ensemble(spec(), small_critic(), 3);
  auto member = ensemble.make_member();
  ensemble.store_member(2, *member);
  models::DaCriticEnsemble other(spec(), small_critic(), 3);
  other.load_member(0, *member);
  const auto a = ensemble.named_parameters(true), b = other.named_parameters(true);
  for (const auto& p : a) EXPECT_TRUE(torch::equal(p.value()[2], b[p.key()][0])) << p.key();
  EXPECT_FALSE(torch::equal(a["head.out2.weight"][1], b["head.out2.weight"][0]));
}

TEST(CriticEnsemble, ALoadFromAnotherSizeNamesTheParameter) {
  models::DaCriticEnsemble ensemble(spec(), small_critic(), 2);
  auto wider = small_critic();
  wider.hidden = 48;
  models::DaCritic single(spec(), wider);
  try {
    ensemble.load_member(0, single);
    FAIL() << "a critic of another size must be refused";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field().rfind("head.out", 0), 0u) << e.field();
    EXPECT_NE(std::string(e.what()).find("ensemble"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ensemble.load_member(2, *ensemble.make_member()), core::Error);  // no member 2
}

TEST(CriticEnsemble, RegistryStacksDaAndListsOtherArchitectures) {
  auto& r = models::Registry::global();
  const nlohmann::json options = {{"embed", 16}, {"heads", 2}, {"cross_layers", 1}};
  EXPECT_TRUE(r.has_stacked_ensemble("da"));
  EXPECT_FALSE(r.has_stacked_ensemble("transformer"));

  // Members start with the weights of singles built one after another from the same seed.
  torch::manual_seed(5);
  const auto ensemble = r.make_critics("da", spec(), options, 2);
  torch::manual_seed(5);
  const auto first = r.make_critic("da", spec(), options),
             second = r.make_critic("da", spec(), options);
  ASSERT_NE(dynamic_cast<models::DaCriticEnsemble*>(ensemble.get()), nullptr);
  const auto stacked = ensemble->named_parameters(true);
  for (const auto& p : first->named_parameters(true))
    EXPECT_TRUE(torch::equal(stacked[p.key()][0], p.value())) << p.key();
  for (const auto& p : second->named_parameters(true))
    EXPECT_TRUE(torch::equal(stacked[p.key()][1], p.value())) << p.key();

  // Without a stacked implementation: a CriticList whose members are the singles.
  Fixture f;
  const DemoBatch b = f.batch();
  torch::manual_seed(6);
  const auto list = r.make_critics("transformer", spec(), {}, 2);
  ASSERT_NE(dynamic_cast<models::CriticList*>(list.get()), nullptr);
  torch::manual_seed(6);
  const auto one = r.make_critic("transformer", spec(), {});
  list->eval();
  one->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor act = torch::rand({7, A});
  const auto q = list->forward(f.obs, act, list->encode(b, f.policy_on_demo), b);
  EXPECT_EQ(q.sizes(), (std::vector<int64_t>{2, 7}));
  EXPECT_TRUE(torch::equal(q[0], one->forward(f.obs, act, one->encode(b, f.policy_on_demo), b)));
  EXPECT_THROW(r.make_critics("nonesuch", spec(), {}, 2), core::Error);
}

namespace {

models::DaActorOptions small_actor() {
  models::DaActorOptions o = itorl::testing::small_actor();
  o.dropout = 0;
  return o;
}

algos::Batch sac_batch(const Fixture& f) {
  algos::Batch b;
  b.demos = f.batch();
  b.observations = f.obs;
  b.next_observations = f.obs + 0.1;
  b.actions = torch::rand({7, A}) * 2 - 1;
  b.rewards = torch::randn({7});
  b.terminated = torch::tensor({0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f});
  return b;
}

// An ensemble of kind `stacked` (DaCriticEnsemble) or a CriticList of DaCritics, its members
// loaded from `singles`.
std::shared_ptr<models::CriticEnsemble> ensemble_of(
    bool stacked, const std::vector<std::shared_ptr<models::Critic>>& singles) {
  std::shared_ptr<models::CriticEnsemble> e;
  auto make = [] { return std::make_shared<models::DaCritic>(spec(), small_critic()); };
  if (stacked)
    e = std::make_shared<models::DaCriticEnsemble>(spec(), small_critic(), 2);
  else
    e = std::make_shared<models::CriticList>(
        std::vector<std::shared_ptr<models::Critic>>{make(), make()}, make);
  for (int64_t i = 0; i < 2; ++i) e->load_member(i, *singles[static_cast<size_t>(i)]);
  return e;
}

}  // namespace

// One SAC update's losses and gradients (actor, every critic member, temperature) agree.
// Parameters after RMSprop steps are not compared: RMSprop divides by the gradient's own running
// scale, so a gradient that is zero in exact arithmetic (the key projection's bias: softmax
// ignores a constant) turns rounding noise into full-size steps.
TEST(CriticEnsemble, SacOnStackedCriticsHasTheGradientsOfSeparateOnes) {
  torch::manual_seed(2);
  Fixture f;
  const algos::Batch batch = sac_batch(f);
  auto actor_a = std::make_shared<models::DaActor>(spec(), small_actor());
  auto actor_b = std::make_shared<models::DaActor>(spec(), small_actor());
  models::copy_by_name(*actor_a, *actor_b);
  std::vector<std::shared_ptr<models::Critic>> singles{
      std::make_shared<models::DaCritic>(spec(), small_critic()),
      std::make_shared<models::DaCritic>(spec(), small_critic())};
  algos::SAC stacked(actor_a, ensemble_of(true, singles), ensemble_of(true, singles), A, {});
  algos::SAC listed(actor_b, ensemble_of(false, singles), ensemble_of(false, singles), A, {});
  torch::manual_seed(100);  // the same policy noise for both
  const auto sa = stacked.compute_gradients(batch);
  torch::manual_seed(100);
  const auto sb = listed.compute_gradients(batch);
  for (const char* stat : {"critic_loss", "actor_loss", "q", "entropy"})
    EXPECT_NEAR(sa.at(stat), sb.at(stat), 1e-5 * (1 + std::abs(sb.at(stat)))) << stat;

  auto close = [](const torch::Tensor& x, const torch::Tensor& y) {
    return max_diff(x, y) <= 1e-5 * (1 + y.abs().max().item<float>());
  };
  const auto a = actor_a->named_parameters(true), b = actor_b->named_parameters(true);
  for (const auto& p : a) {
    ASSERT_TRUE(p.value().grad().defined()) << "actor " << p.key();
    EXPECT_TRUE(close(p.value().grad(), b[p.key()].grad())) << "actor " << p.key();
  }
  const auto st = stacked.critics().named_parameters(true);
  const auto li = listed.critics().named_parameters(true);
  for (int64_t i = 0; i < 2; ++i)
    for (const auto& p : singles[0]->named_parameters(true)) {
      const torch::Tensor g = st[p.key()].grad()[i];
      const torch::Tensor h = li[std::to_string(i) + "." + p.key()].grad();
      EXPECT_GT(h.abs().sum().item<float>(), 0.f) << p.key();
      EXPECT_TRUE(close(g, h)) << "critic " << i << " " << p.key() << " " << max_diff(g, h);
    }
  const auto pa = stacked.parameters(), pb = listed.parameters();
  EXPECT_TRUE(close(pa.back().grad(), pb.back().grad())) << "log alpha";
}

TEST(CriticEnsemble, CheckpointWithSeparateTwinCriticsLoadsIntoTheMembers) {
  torch::manual_seed(3);
  auto actor = std::make_shared<models::DaActor>(spec(), small_actor());
  std::vector<std::shared_ptr<models::Critic>> old;  // critic1, critic2, target1, target2
  for (int i = 0; i < 4; ++i)
    old.push_back(std::make_shared<models::DaCritic>(spec(), small_critic()));

  // The layout itorl 0.2 wrote (algos/checkpoint.h of that version).
  torch::serialize::OutputArchive archive;
  auto sub = [&](const char* name, const torch::nn::Module& m) {
    torch::serialize::OutputArchive a;
    m.save(a);
    archive.write(name, a);
  };
  sub("actor", *actor);
  const char* names[] = {"critic1", "critic2", "target1", "target2"};
  for (int i = 0; i < 4; ++i) sub(names[i], *old[static_cast<size_t>(i)]);
  auto opt = [&](const char* name, std::vector<torch::Tensor> params) {
    torch::optim::RMSprop o(params, torch::optim::RMSpropOptions(1e-3));
    torch::serialize::OutputArchive a;
    o.save(a);
    archive.write(name, a);
  };
  torch::Tensor log_alpha = torch::full({1}, -1.5);
  opt("actor_opt", actor->parameters());
  opt("critic_opt", old[0]->parameters());
  opt("alpha_opt", {log_alpha});
  archive.write("log_alpha", log_alpha);
  archive.write("updates", torch::tensor({int64_t{42}}, torch::kLong));
  std::ostringstream bytes;
  archive.save_to(bytes);

  auto make = [] { return std::make_shared<models::DaCriticEnsemble>(spec(), small_critic(), 2); };
  algos::SAC sac(std::make_shared<models::DaActor>(spec(), small_actor()), make(), make(), A, {});
  torch::serialize::InputArchive in;
  std::istringstream stream(bytes.str());
  in.load_from(stream);
  ::testing::internal::CaptureStderr();
  sac.load(in);
  EXPECT_NE(::testing::internal::GetCapturedStderr().find("RMSprop averages restart"),
            std::string::npos);
  EXPECT_EQ(sac.updates(), 42);
  EXPECT_NEAR(sac.alpha(), std::exp(-1.5), 1e-6);
  auto member = sac.critics().make_member();
  for (int64_t i = 0; i < 2; ++i) {
    sac.critics().store_member(i, *member);
    const auto m = member->named_parameters(true);
    for (const auto& p : old[static_cast<size_t>(i)]->named_parameters(true))
      EXPECT_TRUE(torch::equal(m[p.key()], p.value())) << "critic" << i + 1 << " " << p.key();
  }
}
