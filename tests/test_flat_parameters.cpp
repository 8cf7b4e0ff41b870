#include <gtest/gtest.h>

#include <sstream>

#include "algos/flat_parameters.h"
#include "core/error.h"

// FlatParameters keeps a module's values and collects its gradients in one buffer; FlatOptimizer
// steps as torch::optim::RMSprop and torch::optim::Adam do; a Module::load (new storage per
// parameter) is re-bound.

using namespace itorl;

namespace {

struct Net : torch::nn::Module {
  Net() {
    a = register_module("a", torch::nn::Linear(4, 8));
    b = register_module("b", torch::nn::Linear(8, 3));
  }
  torch::Tensor forward(const torch::Tensor& x) { return b(torch::tanh(a(x))); }
  torch::nn::Linear a{nullptr}, b{nullptr};
};

torch::Tensor loss_of(Net& net, const torch::Tensor& x) { return net.forward(x).pow(2).sum(); }

}  // namespace

TEST(FlatParameters, KeepsValuesAndCollectsGradientsInOneBuffer) {
  torch::manual_seed(0);
  Net net;
  std::vector<torch::Tensor> before;
  for (const auto& p : net.parameters()) before.push_back(p.detach().clone());
  algos::FlatParameters flat(net.parameters(), {2, 2});
  EXPECT_EQ(flat.numel(), 4 * 8 + 8 + 8 * 3 + 3);
  EXPECT_TRUE(flat.attached());
  const auto params = net.parameters();
  for (size_t i = 0; i < params.size(); ++i) EXPECT_TRUE(torch::equal(params[i], before[i]));
  EXPECT_EQ(flat.section_values(0).numel(), 4 * 8 + 8);
  EXPECT_EQ(flat.section_values(1).numel(), 8 * 3 + 3);

  const torch::Tensor x = torch::randn({5, 4});
  flat.zero_grad();
  loss_of(net, x).backward();
  loss_of(net, x).backward();  // accumulates
  Net twin;
  for (size_t i = 0; i < params.size(); ++i) twin.parameters()[i].detach().copy_(before[i]);
  loss_of(twin, x).backward();
  int64_t offset = 0;
  for (size_t i = 0; i < params.size(); ++i) {
    const torch::Tensor expected = 2 * twin.parameters()[i].grad().flatten();
    EXPECT_TRUE(torch::allclose(flat.grads().narrow(0, offset, expected.numel()), expected));
    offset += expected.numel();
  }
  flat.zero_grad();
  EXPECT_EQ(flat.grads().abs().sum().item<float>(), 0.f);
  EXPECT_THROW(algos::FlatParameters(net.parameters(), {1}), core::Error);
  EXPECT_THROW(algos::FlatParameters({params[0], params[0]}), core::Error);
}

TEST(FlatOptimizer, StepsAsTorchRmspropDoes) {
  torch::manual_seed(1);
  Net ours, theirs;
  for (size_t i = 0; i < ours.parameters().size(); ++i)
    theirs.parameters()[i].detach().copy_(ours.parameters()[i]);
  algos::FlatParameters flat(ours.parameters());
  algos::FlatOptimizer opt(flat.values(), flat.grads(), 1e-2, 1e-3);
  torch::optim::RMSprop reference(theirs.parameters(),
                                  torch::optim::RMSpropOptions(1e-2).weight_decay(1e-3));
  for (int k = 0; k < 5; ++k) {
    const torch::Tensor x = torch::randn({6, 4});
    flat.zero_grad();
    loss_of(ours, x).backward();
    opt.step();
    reference.zero_grad();
    loss_of(theirs, x).backward();
    reference.step();
  }
  EXPECT_EQ(opt.steps(), 5);
  for (size_t i = 0; i < ours.parameters().size(); ++i)
    EXPECT_LT((ours.parameters()[i] - theirs.parameters()[i]).abs().max().item<float>(), 1e-6);
  // The parameters moved: a step that changes nothing would pass the comparison too.
  EXPECT_GT(flat.values().abs().sum().item<float>(), 0.f);

  torch::serialize::OutputArchive out;
  opt.save(out);
  std::ostringstream bytes;
  out.save_to(bytes);
  algos::FlatOptimizer other(flat.values(), flat.grads(), 1e-2, 1e-3);
  torch::serialize::InputArchive in;
  std::istringstream stream(bytes.str());
  in.load_from(stream);
  other.load(in);
  EXPECT_EQ(other.steps(), 5);
  EXPECT_TRUE(torch::equal(other.square_avg(), opt.square_avg()));
  algos::FlatOptimizer smaller(flat.values().narrow(0, 0, 10), flat.grads().narrow(0, 0, 10), 1e-2,
                               0);
  std::istringstream again(bytes.str());
  torch::serialize::InputArchive in2;
  in2.load_from(again);
  EXPECT_THROW(smaller.load(in2), core::Error);
}

TEST(FlatOptimizer, AdamStepsAsTorchAdamDoesAndKeepsItsMomentsAcrossASave) {
  torch::manual_seed(3);
  Net ours, theirs;
  for (size_t i = 0; i < ours.parameters().size(); ++i)
    theirs.parameters()[i].detach().copy_(ours.parameters()[i]);
  algos::FlatParameters flat(ours.parameters());
  const auto adam = algos::FlatOptimizer::kind_from("adam", "sac.optimizer");
  algos::FlatOptimizer opt(flat.values(), flat.grads(), 1e-2, 1e-3, adam);
  torch::optim::Adam reference(theirs.parameters(),
                               torch::optim::AdamOptions(1e-2).weight_decay(1e-3));
  const torch::Tensor start = flat.values().clone();
  for (int k = 0; k < 7; ++k) {  // several steps: the bias corrections change with each
    const torch::Tensor x = torch::randn({6, 4});
    flat.zero_grad();
    loss_of(ours, x).backward();
    opt.step();
    reference.zero_grad();
    loss_of(theirs, x).backward();
    reference.step();
  }
  EXPECT_EQ(opt.steps(), 7);
  for (size_t i = 0; i < ours.parameters().size(); ++i)
    EXPECT_LT((ours.parameters()[i] - theirs.parameters()[i]).abs().max().item<float>(), 1e-6);
  // Adam's first step moves every parameter by about lr: far from RMSprop's √(1/(1-α)) lr.
  EXPECT_GT((flat.values() - start).abs().max().item<float>(), 5e-3);
  ASSERT_EQ(opt.state().size(), 2u);

  torch::serialize::OutputArchive out;
  opt.save(out);
  std::ostringstream bytes;
  out.save_to(bytes);
  auto load = [&](algos::FlatOptimizer& into) {
    torch::serialize::InputArchive in;
    std::istringstream stream(bytes.str());
    in.load_from(stream);
    into.load(in);
  };
  algos::FlatOptimizer other(flat.values(), flat.grads(), 1e-2, 1e-3, adam);
  load(other);
  EXPECT_EQ(other.steps(), 7);
  EXPECT_TRUE(torch::equal(other.exp_avg(), opt.exp_avg()));
  EXPECT_TRUE(torch::equal(other.square_avg(), opt.square_avg()));
  // An Adam state is not silently taken for RMSprop's (its v alone would load).
  algos::FlatOptimizer rmsprop(flat.values(), flat.grads(), 1e-2, 1e-3);
  EXPECT_THROW(load(rmsprop), core::Error);
  EXPECT_THROW(algos::FlatOptimizer::kind_from("sgd", "sac.optimizer"), core::Error);
}

TEST(FlatParameters, RebindsParametersAModuleLoadReplaced) {
  torch::manual_seed(2);
  Net saved, net;
  torch::serialize::OutputArchive out;
  saved.save(out);
  std::ostringstream bytes;
  out.save_to(bytes);
  algos::FlatParameters flat(net.parameters());
  torch::serialize::InputArchive in;
  std::istringstream stream(bytes.str());
  in.load_from(stream);
  net.load(in);  // torch sets new storage into each parameter
  EXPECT_FALSE(flat.attached());
  flat.rebind();
  EXPECT_TRUE(flat.attached());
  int64_t offset = 0;
  for (const auto& p : saved.parameters()) {
    EXPECT_TRUE(torch::equal(flat.values().narrow(0, offset, p.numel()), p.flatten()));
    offset += p.numel();
  }
  flat.values().add_(1.0);  // a write to the buffer is a write to the parameters
  EXPECT_TRUE(torch::equal(net.parameters()[0], saved.parameters()[0] + 1.0));
}
