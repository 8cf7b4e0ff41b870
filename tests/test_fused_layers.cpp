#include <gtest/gtest.h>

#include <functional>
#include <vector>

#include "algos/policy.h"
#include "algos/sac.h"
#include "da_fixture.h"
#include "models/attention_kernel.h"
#include "models/da_networks.h"
#include "models/flop_counter.h"
#include "models/fused_layers.h"

// models::fused computes what torch's own operators compute, forward and every gradient, within
// 1e-5: one network's layers and a stacked ensemble's, an input shared by every member, the
// activation and the scale, and the dropout drawing the same mask from the same generator state;
// then the DA networks with `fused` on against the same networks with it off, over every DA
// option, with padded demos, dropout on and off; then one whole SAC update.

namespace F = torch::nn::functional;
namespace fused = itorl::models::fused;

namespace {

float max_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<float>();
}

torch::Tensor leaf(const torch::Tensor& t) { return t.detach().clone().requires_grad_(true); }

// Runs `f` on fresh leaves of `inputs` twice (fused, then torch), backward through a random
// linear loss, and compares the outputs and every input's gradient.
void expect_same(const std::vector<torch::Tensor>& inputs,
                 const std::function<torch::Tensor(const std::vector<torch::Tensor>&)>& fast,
                 const std::function<torch::Tensor(const std::vector<torch::Tensor>&)>& slow,
                 uint64_t seed = 7) {
  std::vector<torch::Tensor> a, b;
  for (const auto& t : inputs) {
    a.push_back(leaf(t));
    b.push_back(leaf(t));
  }
  torch::manual_seed(seed);
  const torch::Tensor ya = fast(a);
  torch::manual_seed(seed);
  const torch::Tensor yb = slow(b);
  ASSERT_EQ(ya.sizes(), yb.sizes());
  EXPECT_LT(max_diff(ya, yb), 1e-5);
  const torch::Tensor probe = torch::randn(ya.sizes());
  (ya * probe).sum().backward();
  (yb * probe).sum().backward();
  for (size_t i = 0; i < inputs.size(); ++i) {
    ASSERT_TRUE(a[i].grad().defined()) << "input " << i;
    EXPECT_LT(max_diff(a[i].grad(), b[i].grad()), 1e-5) << "input " << i;
  }
}

torch::Tensor ensemble_linear(const torch::Tensor& x, const torch::Tensor& w,
                              const torch::Tensor& b) {  // x (E, ..., in)
  const int64_t E = w.size(0);
  auto shape = x.sizes().vec();
  shape.back() = w.size(1);
  return torch::baddbmm(b.unsqueeze(1), x.reshape({E, -1, w.size(2)}), w.transpose(1, 2))
      .view(shape);
}

}  // namespace

TEST(FusedLayers, LinearEqualsTorchsWithAndWithoutActivationAndScale) {
  const std::vector<torch::Tensor> in{torch::randn({3, 7, 12}), torch::randn({5, 12}),
                                      torch::randn({5})};
  for (const bool leaky : {false, true})
    for (const double scale : {1.0, 0.35}) {
      SCOPED_TRACE(std::to_string(leaky) + " " + std::to_string(scale));
      expect_same(
          in, [&](const auto& v) { return fused::linear(v[0], v[1], v[2], leaky, scale); },
          [&](const auto& v) {
            const torch::Tensor z = F::linear(v[0], v[1], v[2]) * scale;
            return leaky ? F::leaky_relu(z) : z;
          });
    }
}

TEST(FusedLayers, EnsembleLinearEqualsBatchedProductsPerMemberAndOnASharedInput) {
  const int64_t E = 3;
  const torch::Tensor w = torch::randn({E, 6, 9}), b = torch::randn({E, 6});
  // Member by member.
  expect_same(
      {torch::randn({E, 4, 5, 9}), w, b},
      [](const auto& v) { return fused::linear(v[0], v[1], v[2], true); },
      [](const auto& v) { return F::leaky_relu(ensemble_linear(v[0], v[1], v[2])); });
  // One input for every member: linear_shared, and a broadcast view handed to linear().
  const auto expanded = [&](const torch::Tensor& x) {
    auto shape = x.sizes().vec();
    shape.insert(shape.begin(), E);
    return x.unsqueeze(0).expand(shape);
  };
  const std::vector<torch::Tensor> in{torch::randn({4, 5, 9}), w, b};
  const auto slow = [&](const auto& v) { return ensemble_linear(expanded(v[0]), v[1], v[2]); };
  expect_same(
      in, [](const auto& v) { return fused::linear_shared(v[0], v[1], v[2], false); }, slow);
  expect_same(
      in, [&](const auto& v) { return fused::linear(expanded(v[0]), v[1], v[2], false); }, slow);
}

TEST(FusedLayers, ResidualNormEqualsTorchsAddAndNormWithAndWithoutDropout) {
  const int64_t dim = 16, in = 24;
  const std::vector<torch::Tensor> inputs{torch::randn({2, 5, dim}), torch::randn({2, 5, in}),
                                          torch::randn({dim, in}),   torch::randn({dim}),
                                          torch::randn({dim}),       torch::randn({dim})};
  for (const double p : {0.0, 0.1}) {
    for (const bool training : {true, false}) {
      SCOPED_TRACE(std::to_string(p) + (training ? " train" : " eval"));
      expect_same(
          inputs,
          [&](const auto& v) {
            return fused::residual_norm(v[0], v[1], v[2], v[3], v[4], v[5], p, training);
          },
          [&](const auto& v) {
            const torch::Tensor u = F::dropout(F::linear(v[1], v[2], v[3]),
                                               F::DropoutFuncOptions().p(p).training(training));
            return F::layer_norm(v[0] + u, F::LayerNormFuncOptions({dim}).weight(v[4]).bias(v[5]));
          });
    }
  }
}

TEST(FusedLayers, EnsembleResidualNormEqualsTheStackedLayersPerMember) {
  const int64_t E = 2, dim = 8, in = 8;
  const std::vector<torch::Tensor> inputs{torch::randn({E, 3, 4, dim}), torch::randn({E, 3, 4, in}),
                                          torch::randn({E, dim, in}),   torch::randn({E, dim}),
                                          torch::randn({E, dim}),       torch::randn({E, dim})};
  const auto per_member = [](const torch::Tensor& p) { return p.view({p.size(0), 1, 1, -1}); };
  expect_same(
      inputs,
      [](const auto& v) {
        return fused::residual_norm(v[0], v[1], v[2], v[3], v[4], v[5], 0.2, true);
      },
      [&](const auto& v) {
        const torch::Tensor u = F::dropout(ensemble_linear(v[1], v[2], v[3]),
                                           F::DropoutFuncOptions().p(0.2).training(true));
        return torch::addcmul(per_member(v[5]), torch::layer_norm(v[0] + u, {dim}),
                              per_member(v[4]));
      });
}

TEST(FusedLayers, DropoutDropsUnitsAndGivesNoGradientThroughThem) {
  const torch::Tensor x = torch::zeros({1, 400}), h = torch::ones({1, 1}, torch::requires_grad());
  const torch::Tensor w = torch::ones({400, 1}, torch::requires_grad()), b = torch::zeros({400});
  // A layer norm of one row: with x = 0 the row is the dropped product, so its zeros show.
  const torch::Tensor y =
      fused::residual_norm(x, h, w, b, torch::ones({400}), torch::zeros({400}), 0.5, true);
  const int64_t dropped = (y < 0).sum().item<int64_t>();
  EXPECT_GT(dropped, 150);
  EXPECT_LT(dropped, 250);
  const torch::Tensor kept = (y > 0).to(torch::kFloat).squeeze(0);
  (y * torch::randn({1, 400})).sum().backward();
  // The weights of dropped units get no gradient.
  EXPECT_EQ((w.grad().squeeze(1) * (1 - kept)).abs().sum().item<float>(), 0.0f);
  EXPECT_GT((w.grad().squeeze(1) * kept).abs().sum().item<float>(), 0.0f);
}

TEST(FusedLayers, RefusesInputsThatDoNotFitTheLayer) {
  EXPECT_THROW(fused::linear(torch::randn({2, 5}), torch::randn({3, 4}), torch::randn({3}), false),
               std::invalid_argument);
  EXPECT_THROW(fused::linear(torch::randn({2, 4}, torch::kDouble), torch::randn({3, 4}),
                             torch::randn({3}), false),
               std::invalid_argument);
  EXPECT_THROW(
      fused::linear(torch::randn({3, 2, 4}), torch::randn({2, 3, 4}), torch::randn({2, 3}), false),
      std::invalid_argument);  // 3 members' inputs for a 2-member ensemble
  // The same as a broadcast view of one input, and per-member vectors of the wrong size.
  EXPECT_THROW(fused::linear(torch::randn({2, 4}).unsqueeze(0).expand({3, 2, 4}),
                             torch::randn({2, 3, 4}), torch::randn({2, 3}), false),
               std::invalid_argument);
  EXPECT_THROW(
      fused::linear(torch::randn({2, 2, 4}), torch::randn({2, 3, 4}), torch::randn({3}), false),
      std::invalid_argument);  // one member's bias for two
  EXPECT_THROW(fused::residual_norm(torch::randn({2, 5, 3}), torch::randn({2, 5, 4}),
                                    torch::randn({2, 3, 4}), torch::randn({2, 3}), torch::ones({3}),
                                    torch::zeros({2, 3}), 0.0, false),
               std::invalid_argument);  // γ of one member
}

// Dropout 1 drops every unit without drawing from the generator, as torch's does.
TEST(FusedLayers, DropoutOneDropsEverythingAndDrawsNothing) {
  const torch::Tensor x = torch::randn({4, 6}), h = torch::randn({4, 5});
  const torch::Tensor w = torch::randn({6, 5}), b = torch::randn({6});
  torch::manual_seed(21);
  const torch::Tensor y =
      fused::residual_norm(x, h, w, b, torch::ones({6}), torch::zeros({6}), 1.0, true);
  const torch::Tensor after = torch::rand({8});
  torch::manual_seed(21);
  EXPECT_TRUE(torch::equal(after, torch::rand({8})));
  EXPECT_LT(max_diff(y, F::layer_norm(x, F::LayerNormFuncOptions({6}))), 1e-5);
}

namespace {

using itorl::testing::DemoFixture;
namespace models = itorl::models;

models::ModelSpec normalised_spec() {
  models::ModelSpec s = itorl::testing::da_spec();
  s.observation_mean = {0.1f, -0.2f, 0.f, 0.3f, 0.f};
  s.observation_std = {1.f, 2.f, 0.5f, 1.f, 3.f};
  return s;
}

// The largest difference relative to the reference's scale (1 at least).
float relative_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return max_diff(a, b) / std::max(1.0f, b.abs().max().item<float>());
}

// Every parameter's gradient of `a` equals `b`'s (same names: the same architecture).
void expect_same_gradients(const torch::nn::Module& a, const torch::nn::Module& b) {
  const auto pb = b.named_parameters(true);
  int compared = 0;
  for (const auto& p : a.named_parameters(true)) {
    const torch::Tensor* q = pb.find(p.key());
    ASSERT_NE(q, nullptr) << p.key();
    ASSERT_TRUE(q->grad().defined()) << p.key();
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_LT(relative_diff(p.value().grad(), q->grad()), 1e-5) << p.key();
    ++compared;
  }
  EXPECT_GT(compared, 10);
}

// A net built twice, fused and not, with the same parameters; `run` gives its outputs' loss.
template <class Net, class Make, class Run>
void expect_fused_network_equal(const Make& make, const Run& run) {
  std::shared_ptr<Net> fast = make(true), slow = make(false);
  models::copy_by_name(*slow, *fast);
  torch::manual_seed(11);
  const torch::Tensor la = run(*fast);
  torch::manual_seed(11);
  const torch::Tensor lb = run(*slow);
  EXPECT_LT(relative_diff(la, lb), 1e-5);
  la.sum().backward();
  lb.sum().backward();
  expect_same_gradients(*fast, *slow);
}

}  // namespace

TEST(FusedNetworks, TheDaActorEqualsTorchsPathOverItsOptionsWithPaddingAndDropout) {
  for (const std::string values : {"action", "state_action"})
    for (const double dropout : {0.0, 0.1}) {
      SCOPED_TRACE(values + " dropout " + std::to_string(dropout));
      torch::manual_seed(3);
      DemoFixture f;
      const models::DemoBatch b = f.batch();
      const torch::Tensor probe = torch::randn({7, 2 * itorl::testing::kA});
      expect_fused_network_equal<models::DaActor>(
          [&](bool fused) {
            models::DaActorOptions o = itorl::testing::small_actor();
            o.values = values;
            o.dropout = dropout;
            o.fused = fused;
            return std::make_shared<models::DaActor>(normalised_spec(), o);
          },
          [&](models::DaActor& actor) {
            actor.train();
            const models::DemoContext c = actor.encode(b);
            std::vector<torch::Tensor> attention;
            const models::PolicyOutput out = actor.forward(f.obs, c, b, &attention);
            EXPECT_EQ(attention.size(), 2u);
            return (torch::cat({out.mean, out.log_std}, 1) * probe).sum().view({1});
          });
    }
}

TEST(FusedNetworks, TheDaCriticAndItsStackedEnsembleEqualTorchsPathInBothLayouts) {
  for (const std::string layout : {"paper", "reference"})
    for (const double dropout : {0.0, 0.1}) {
      SCOPED_TRACE(layout + " dropout " + std::to_string(dropout));
      torch::manual_seed(4);
      DemoFixture f;
      const models::DemoBatch b = f.batch();
      const auto options = [&](bool fused) {
        models::DaCriticOptions o = itorl::testing::small_critic();
        o.layout = layout;
        o.dropout = dropout;
        o.fused = fused;
        return o;
      };
      // Actions that need a gradient (the actor loss's path Q(s, π(s))) are compared too.
      const torch::Tensor actions = f.act.clone().requires_grad_(true);
      std::vector<torch::Tensor> action_grads;
      const auto q_loss = [&](auto& critic) {
        critic.train();
        const models::DemoContext c = critic.encode(b, f.policy_on_demo);
        const torch::Tensor a = actions.detach().clone().requires_grad_(true);
        const torch::Tensor q = critic.forward(f.obs, a, c, b);
        action_grads.push_back(torch::autograd::grad({q.sum()}, {a}, {}, true)[0]);
        return (q * q).sum().view({1});
      };
      expect_fused_network_equal<models::DaCritic>(
          [&](bool fused) {
            return std::make_shared<models::DaCritic>(normalised_spec(), options(fused));
          },
          q_loss);
      ASSERT_EQ(action_grads.size(), 2u);
      EXPECT_LT(relative_diff(action_grads[0], action_grads[1]), 1e-5);
      action_grads.clear();
      expect_fused_network_equal<models::DaCriticEnsemble>(
          [&](bool fused) {
            return std::make_shared<models::DaCriticEnsemble>(normalised_spec(), options(fused), 3);
          },
          q_loss);
      ASSERT_EQ(action_grads.size(), 2u);
      EXPECT_LT(relative_diff(action_grads[0], action_grads[1]), 1e-5);
    }
}

// One whole SAC update (critics, actor through the critics, temperature) with every network
// fused equals the update with none fused: losses and the whole gradient buffer.
TEST(FusedNetworks, ASacUpdateWithFusedNetworksHasTheLossesAndGradientsOfTorchsPath) {
  for (const double dropout : {0.0, 0.1}) {
    SCOPED_TRACE("dropout " + std::to_string(dropout));
    torch::manual_seed(5);
    DemoFixture f;
    itorl::algos::Batch batch;
    batch.demos = f.batch();
    batch.observations = f.obs;
    batch.next_observations = torch::randn({7, itorl::testing::kS});
    batch.actions = f.act;
    batch.rewards = torch::randn({7});
    batch.terminated = torch::zeros({7});
    const auto make = [&](bool fused) {
      models::DaActorOptions ao = itorl::testing::small_actor();
      models::DaCriticOptions co = itorl::testing::small_critic();
      ao.dropout = co.dropout = dropout;
      ao.fused = co.fused = fused;
      torch::manual_seed(6);  // the same initial parameters in both
      auto actor = std::make_shared<models::DaActor>(normalised_spec(), ao);
      auto critics = std::make_shared<models::DaCriticEnsemble>(normalised_spec(), co, 2);
      auto targets = std::make_shared<models::DaCriticEnsemble>(normalised_spec(), co, 2);
      return std::make_unique<itorl::algos::SAC>(actor, critics, targets, itorl::testing::kA,
                                                 itorl::algos::SacOptions{});
    };
    auto fast = make(true), slow = make(false);
    models::FlopCount fast_work, slow_work;
    torch::manual_seed(8);
    std::map<std::string, double> sa, sb;
    {
      models::FlopCounter counter;
      sa = fast->compute_gradients(batch);
      fast_work = counter.count();
    }
    torch::manual_seed(8);
    {
      models::FlopCounter counter;
      sb = slow->compute_gradients(batch);
      slow_work = counter.count();
    }
    // The same arithmetic in a fraction of the operator calls.
    EXPECT_NEAR(fast_work.total(), slow_work.total(), 0.01 * slow_work.total());
    EXPECT_LT(fast_work.operators * 2, slow_work.operators);
    for (const auto& [key, value] : sb)
      EXPECT_NEAR(sa.at(key), value, 1e-5 * std::max(1.0, std::abs(value))) << key;
    EXPECT_LT(relative_diff(fast->gradient_buffer(), slow->gradient_buffer()), 1e-5);
    EXPECT_GT(slow->gradient_buffer().abs().sum().item<float>(), 0.0f);
  }
}

// Acting: the DA actor's raw rows (DaActor::infer with `fused`, evaluation mode) compute what its
// forward computes, on many rows (gemm) and on one (gemv), under padded demos, for both kinds of
// values and for the paper's head width (hd 2) as well as a wider one.
TEST(FusedRows, TheDaActorsRawRowsEqualItsForwardOnManyRowsAndOnOne) {
  for (const std::string values : {"action", "state_action"})
    for (const int64_t heads : {int64_t{4}, int64_t{8}}) {
      SCOPED_TRACE(values + " heads " + std::to_string(heads));
      torch::manual_seed(5);
      DemoFixture f;
      const models::DemoBatch b = f.batch();
      models::DaActorOptions o = itorl::testing::small_actor();
      o.values = values;
      o.heads = heads;
      o.dropout = 0.1;  // evaluation mode: no dropout on either path
      models::DaActor actor(normalised_spec(), o);
      actor.eval();
      c10::InferenceMode inference;
      const models::DemoContext c = actor.encode(b);
      int64_t forward_calls = 0, infer_calls = 0;
      models::PolicyOutput slow, fast;
      {
        models::FlopCounter counter;
        slow = actor.forward(f.obs, c, b);
        forward_calls = counter.count().operators;
      }
      {
        models::FlopCounter counter;
        fast = actor.infer(f.obs, c, b);
        infer_calls = counter.count().operators;
        EXPECT_GT(counter.count().total(), 0.0);
      }
      EXPECT_LT(infer_calls, 10) << "the raw path ran no layer through torch's operators";
      EXPECT_GT(forward_calls, 5 * infer_calls);
      EXPECT_LT(relative_diff(fast.mean, slow.mean), 1e-5);
      EXPECT_LT(relative_diff(fast.log_std, slow.log_std), 1e-5);
      for (int64_t i = 0; i < f.obs.size(0); ++i) {  // one row at a time, each under its demo
        const models::DemoBatch one = b.with_index(b.index.narrow(0, i, 1));
        const models::PolicyOutput row = actor.infer(f.obs.narrow(0, i, 1), c, one);
        EXPECT_LT(relative_diff(row.mean, slow.mean.narrow(0, i, 1)), 1e-5) << "row " << i;
        EXPECT_LT(relative_diff(row.log_std, slow.log_std.narrow(0, i, 1)), 1e-5) << "row " << i;
      }
    }
}

TEST(FusedRows, AttendRowsEqualsAttendOnProjectedAndOnDenseKeys) {
  torch::manual_seed(9);
  const int64_t D = 3, h = 4, T = 7, hd = 3, rows = 5;
  const torch::Tensor padding = torch::zeros({D, T}, torch::kBool);
  padding[1].narrow(0, 4, 3).fill_(true);
  const torch::Tensor bias = models::attention_bias(padding);
  const torch::Tensor index = torch::tensor({2, 0, 1, 1, 0}, torch::kLong);
  const torch::Tensor q = torch::randn({rows, h * hd});
  // the layers' projections: (D, T, h·hd) seen per head; and the same values made dense
  const torch::Tensor k = torch::randn({D, T, h * hd}).view({D, T, h, hd}).transpose(1, 2);
  const torch::Tensor v = torch::randn({D, T, h * hd}).view({D, T, h, hd}).transpose(1, 2);
  // the reference: each row its own group under its demo's keys
  const torch::Tensor qg = q.view({rows, 1, h, hd}).transpose(1, 2);  // (rows, h, 1, hd)
  const torch::Tensor expected =
      torch::softmax(torch::matmul(qg, k.index_select(0, index).transpose(-2, -1)) +
                         bias.index_select(0, index),
                     -1)
          .matmul(v.index_select(0, index))
          .transpose(1, 2)
          .reshape({rows, h * hd});
  for (const bool dense : {false, true}) {
    SCOPED_TRACE(dense ? "dense keys" : "projected keys");
    torch::Tensor out = torch::empty({rows, h * hd});
    models::attend_rows(q.data_ptr<float>(), rows, index.data_ptr<int64_t>(),
                        dense ? k.contiguous() : k, dense ? v.contiguous() : v, bias,
                        out.data_ptr<float>());
    EXPECT_LT(max_diff(out, expected), 1e-5);
  }
  // padded steps get no weight: changing their values changes nothing
  torch::Tensor v2 = v.clone();
  v2[1].narrow(1, 4, 3).fill_(1e6);
  torch::Tensor a = torch::empty({rows, h * hd}), c = torch::empty({rows, h * hd});
  models::attend_rows(q.data_ptr<float>(), rows, index.data_ptr<int64_t>(), k, v, bias,
                      a.data_ptr<float>());
  models::attend_rows(q.data_ptr<float>(), rows, index.data_ptr<int64_t>(), k.contiguous(), v2,
                      bias, c.data_ptr<float>());
  EXPECT_LT(max_diff(a, c), 1e-5);
  const int64_t bad[] = {3};
  EXPECT_THROW(models::attend_rows(q.data_ptr<float>(), 1, bad, k, v, bias, a.data_ptr<float>()),
               std::invalid_argument);
}

// DemoPolicy acts through infer(): the actions equal the squashed forward, one env or several.
TEST(FusedRows, ADemoPolicyActsWithTheRawRowsAsForwardWould) {
  torch::manual_seed(4);
  DemoFixture f;
  models::DaActor actor(normalised_spec(), itorl::testing::small_actor());
  itorl::algos::DemoPolicy policy(actor);
  policy.set_demos({&f.demos[2], &f.demos[0], &f.demos[2]});
  // One observation for all three envs: only the demo tells them apart.
  itorl::core::MatrixRF obs(3, itorl::testing::kS);
  obs.rowwise() = itorl::core::MatrixRF::Random(1, itorl::testing::kS).row(0);
  const itorl::core::MatrixRF fast = policy.act(obs, true);
  torch::Tensor attention;
  const itorl::core::MatrixRF slow = policy.act(obs, true, &attention);  // torch's path
  ASSERT_TRUE(attention.defined());
  EXPECT_LT((fast - slow).cwiseAbs().maxCoeff(), 1e-5f);
  EXPECT_LT((fast.row(0) - fast.row(2)).cwiseAbs().maxCoeff(), 1e-6f);  // the same demo
  EXPECT_GT((fast.row(0) - fast.row(1)).cwiseAbs().maxCoeff(), 1e-4f);  // another demo
}

// Hundreds of rows (SAC's pass over every demo state) go through forward()'s grouped products,
// faster there: infer() is then forward() itself, bit for bit.
TEST(FusedRows, ManyRowsGoThroughForwardsGroupedProducts) {
  torch::manual_seed(6);
  DemoFixture f;
  models::DaActor actor(normalised_spec(), itorl::testing::small_actor());
  actor.eval();
  c10::InferenceMode inference;
  const torch::Tensor index = torch::randint(0, 3, {65}, torch::kLong);
  const models::DemoBatch b = f.batch().with_index(index);
  const torch::Tensor obs = torch::randn({65, itorl::testing::kS});
  const models::DemoContext c = actor.encode(b);
  const models::PolicyOutput fast = actor.infer(obs, c, b), slow = actor.forward(obs, c, b);
  EXPECT_TRUE(torch::equal(fast.mean, slow.mean));
  EXPECT_TRUE(torch::equal(fast.log_std, slow.log_std));
}
