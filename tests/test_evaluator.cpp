// algos::evaluate: which demo each episode's policy is handed (its own, or with --demo-shift
// another task's), seen through a stub actor that records what it gets.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include "algos/evaluator.h"
#include "envs/registry.h"

namespace {
using namespace itorl;

// Records, for the first step after each encoding, how many samples start where the demo they
// were handed starts (the palm's x, y: a manipulation task's own, never perturbed at execution);
// acts with zero actions.
class RecordingActor : public models::Actor {
 public:
  explicit RecordingActor(int64_t action_dim) : action_dim_(action_dim) {}
  models::DemoContext encode(const models::DemoBatch&) override {
    fresh_ = true;
    return {};
  }
  models::PolicyOutput forward(const torch::Tensor& observations, const models::DemoContext&,
                               const models::DemoBatch& demos,
                               std::vector<torch::Tensor>*) override {
    const int64_t B = observations.size(0);
    if (fresh_) {
      for (int64_t b = 0; b < B; ++b) {
        const torch::Tensor first = demos.states[demos.index[b].item<int64_t>()][0].narrow(0, 0, 2);
        ++starts;
        if (torch::allclose(observations[b].narrow(0, 0, 2), first, 0, 1e-6)) ++in_handed_demo;
      }
      fresh_ = false;
    }
    return {torch::zeros({B, action_dim_}), torch::zeros({B, action_dim_})};
  }
  int starts = 0, in_handed_demo = 0;

 private:
  int64_t action_dim_;
  bool fresh_ = false;
};

struct Handed {
  int starts, in_handed_demo;
};

Handed evaluate_with_shift(int shift) {
  // Every grasp task starts the palm somewhere else (the cubes are perturbed at execution).
  const auto suite = envs::make_preset_suite("manip/grasp", "tiny");
  const core::DemoSet demos = suite->generate(3, nullptr);
  RecordingActor actor(suite->spec().action_dim);
  algos::EvalOptions options;
  options.episodes = 8;
  options.envs = 4;
  options.demo_shift = shift;
  const auto results = algos::evaluate(actor, *suite, demos, options, 1, "seen");
  EXPECT_EQ(results.at("seen").episodes, std::min<int>(8, demos.indices("train").size()));
  return {actor.starts, actor.in_handed_demo};
}

TEST(Evaluator, EachEpisodesPolicyIsHandedTheDemoOfItsOwnTask) {
  const Handed h = evaluate_with_shift(0);
  ASSERT_GT(h.starts, 1);
  EXPECT_EQ(h.in_handed_demo, h.starts);
}

TEST(Evaluator, DemoShiftHandsEveryEpisodeAnotherTasksDemo) {
  const Handed h = evaluate_with_shift(1);
  ASSERT_GT(h.starts, 1);
  EXPECT_EQ(h.in_handed_demo, 0);
  // Shifting by the split's size is no shift at all (cyclic).
  const auto suite = envs::make_preset_suite("manip/grasp", "tiny");
  const int n = static_cast<int>(suite->generate(3, nullptr).indices("train").size());
  const Handed cyclic = evaluate_with_shift(n);
  EXPECT_EQ(cyclic.in_handed_demo, cyclic.starts);
}

}  // namespace
