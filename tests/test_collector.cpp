#include <gtest/gtest.h>

#include <sstream>

#include "algos/collector.h"
#include "core/error.h"
#include "envs/registry.h"
#include "models/da_networks.h"
#include "trainer_fixture.h"

using namespace itorl;

namespace {
// Reacher's episodes end only by running out of time (success is judged at the last step), so
// every terminal flag in its replay is one the collector chose to store.
struct ReacherCollection {
  nlohmann::json config = itorl::testing::tiny_train_config(1, {"suite.name=control/reacher"});
  std::unique_ptr<envs::TaskSuite> suite = envs::make_suite(config);
  core::DemoSet demos = suite->generate(1, nullptr);
  std::vector<const core::Demo*> train;
  algos::ImitatorReward reward{algos::RewardOptions{}};
  std::unique_ptr<algos::ReplayBuffer> replay;
  std::shared_ptr<models::DaActor> actor;
  std::unique_ptr<algos::DemoPolicy> policy;
  core::Rng rng{7};

  ReacherCollection() {
    for (const auto& d : demos.demos)
      if (d.task.split == core::kSplitTrain) train.push_back(&d);
    replay = std::make_unique<algos::ReplayBuffer>(train, algos::ReplayOptions{}, reward);
    models::ModelSpec spec;
    spec.observation_dim = suite->spec().observation_dim;
    spec.action_dim = suite->spec().action_dim;
    spec.task_param_dim = suite->spec().task_param_dim;
    models::DaActorOptions o;
    o.embed = 8, o.heads = 2, o.encoder_layers = 1, o.cross_layers = 1, o.feed_forward = 8;
    actor = std::make_shared<models::DaActor>(spec, o);
    policy = std::make_unique<algos::DemoPolicy>(*actor);
  }

  algos::Collector make(algos::CollectorOptions o = {}) {
    o.envs = 4;
    o.threads = 1;
    return algos::Collector(*suite, train, o, reward, *replay, *policy, rng);
  }

  // Collects `steps` random steps on 4 envs; returns (terminal flags stored, episodes ended).
  std::pair<double, int64_t> collect(bool timeout_terminal, int steps) {
    algos::CollectorOptions o;
    o.timeout_terminal = timeout_terminal;
    algos::Collector collector = make(o);
    for (int i = 0; i < steps; ++i) collector.collect(true);
    torch::serialize::OutputArchive out;
    replay->save(out);
    std::stringstream bytes;
    out.save_to(bytes);
    torch::serialize::InputArchive in;
    in.load_from(bytes);
    double terminal = 0;
    for (size_t d = 0; d < train.size(); ++d) {
      torch::Tensor t;
      in.read("replay/" + std::to_string(d) + "/terminated", t);
      terminal += t.sum().item<double>();
    }
    return {terminal, collector.finished()};
  }
};
// Loads into `to` what `from` saves, through the bytes of a checkpoint.
void resume(algos::Collector& to, const algos::Collector& from) {
  torch::serialize::OutputArchive out;
  from.save(out);
  std::stringstream bytes;
  out.save_to(bytes);
  torch::serialize::InputArchive in;
  in.load_from(bytes);
  to.load(in);
}
}  // namespace

TEST(Collector, ATimeOutIsStoredAsTerminalOnlyWithTimeoutTerminal) {
  {
    ReacherCollection bootstrapped;
    const auto [terminal, ended] = bootstrapped.collect(false, 120);
    ASSERT_GE(ended, 4);  // Reacher's episodes are at most 50 steps: several ended
    EXPECT_EQ(terminal, 0.0);
  }
  ReacherCollection ends;
  const auto [terminal, ended] = ends.collect(true, 120);
  ASSERT_GE(ended, 4);
  EXPECT_EQ(terminal, static_cast<double>(ended));  // one terminal flag per time-out
}

TEST(Collector, FailureWeightedDrawsRecordEveryEpisodesOutcomeAndACheckpointCarriesThem) {
  ReacherCollection c;
  algos::CollectorOptions o;
  o.failure_weighted = 0.9;
  o.failure_window = 100;  // more than the episodes: every outcome is kept
  algos::Collector collector = c.make(o);
  for (int i = 0; i < 200; ++i) collector.collect(true);
  size_t recorded = 0;
  for (int d = 0; d < collector.sampler().demos(); ++d)
    recorded += collector.sampler().outcomes(d).size();
  ASSERT_GE(collector.finished(), 8);
  EXPECT_EQ(recorded, static_cast<size_t>(collector.finished()));  // every ended episode

  algos::Collector resumed = c.make(o);
  resume(resumed, collector);
  for (int d = 0; d < collector.sampler().demos(); ++d)
    EXPECT_EQ(resumed.sampler().outcomes(d), collector.sampler().outcomes(d));

  // A checkpoint written with uniform draws has no outcomes to resume failure weighting from.
  algos::Collector uniform = c.make(), weighted = c.make(o);
  try {
    resume(weighted, uniform);
    FAIL() << "loaded outcomes that were never written";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("collector/outcomes"), std::string::npos) << e.what();
  }
}
