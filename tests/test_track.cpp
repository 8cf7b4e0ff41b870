// Method `track` (algos::TrackPolicy): the demo-tracing floor. It plays the action of the demo
// state nearest in feature space, learns nothing, and `itorl train` only evaluates it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "algos/evaluator.h"
#include "core/error.h"
#include "core/rng.h"
#include "envs/registry.h"
#include "tests/test_support.h"

namespace {
using namespace itorl;
namespace fs = std::filesystem;

core::DemoSet tiny_demos(const std::string& suite_name, std::unique_ptr<envs::TaskSuite>& suite) {
  suite = envs::make_preset_suite(suite_name, "tiny");
  return suite->generate(3, nullptr);
}

// Started on each seen demo of maze/single/noobs/coord, `policy` plays the demo's actions one by
// one, passes through its states and succeeds where it did.
void expect_retraces_its_demos(algos::TrackPolicy& policy) {
  std::unique_ptr<envs::TaskSuite> suite;
  const core::DemoSet set = tiny_demos("maze/single/noobs/coord", suite);
  auto env = suite->make_env();
  int checked = 0;
  for (const int i : set.indices(core::kSplitTrain)) {
    const core::Demo& demo = set.demos[static_cast<size_t>(i)];
    envs::Task task;
    task.info = demo.task;
    task.demo = &demo;
    core::MatrixRF obs(1, suite->spec().observation_dim);
    obs.row(0) = env->reset(task, 7).transpose();
    policy.set_demos({&demo});
    for (int t = 0;; ++t) {
      ASSERT_LT(t, demo.length()) << "demo " << i << " ran past its demo";
      const core::MatrixRF a = policy.act(obs, {env.get()});
      EXPECT_EQ(a, demo.actions.row(t)) << "demo " << i << " step " << t;
      const envs::StepResult r = env->step(a.row(0).transpose());
      EXPECT_LT((env->features().transpose() - demo.features.row(t + 1)).norm(), 1e-5)
          << "demo " << i << " step " << t;
      obs.row(0) = r.observation.transpose();
      if (r.terminated || r.truncated) {
        EXPECT_TRUE(r.info.success) << "demo " << i;
        EXPECT_EQ(t + 1, demo.length()) << "demo " << i;
        break;
      }
    }
    ++checked;
  }
  EXPECT_GT(checked, 0);
  const auto results = algos::evaluate(policy, *suite, set, algos::EvalOptions{});
  EXPECT_DOUBLE_EQ(results.at("seen").success, 1.0);
}

}  // namespace

TEST(Track, StartedOnItsDemoWithoutObstaclesItRetracesTheDemoStepForStep) {
  algos::TrackPolicy policy;  // track.match=features, the default
  expect_retraces_its_demos(policy);
}

TEST(Track, MatchingOnTheObservationItAlsoRetracesTheDemoStepForStep) {
  algos::TrackPolicy policy(algos::TrackOptions{"observation"});
  expect_retraces_its_demos(policy);
}

TEST(Track, OffItsDemoItPlaysTheNearestDemoStatesAction) {
  std::unique_ptr<envs::TaskSuite> suite;
  const core::DemoSet set = tiny_demos("maze/single/noobs/coord", suite);
  const core::Demo& demo = set.demos.front();
  ASSERT_GE(demo.length(), 3);
  auto env = suite->make_env();
  envs::Task task;
  task.info = demo.task;
  // A start near the demo's third state (restored, as training starts are): the policy plays
  // that step's action, not the first.
  core::Rng rng(1);
  task.start = env->start_state(demo, 2, 0.05, rng);
  core::MatrixRF obs(1, suite->spec().observation_dim);
  obs.row(0) = env->reset(task, 1).transpose();
  algos::TrackPolicy policy;
  policy.set_demos({&demo});
  EXPECT_EQ(policy.act(obs, {env.get()}), demo.actions.row(2));
  EXPECT_THROW(policy.act(obs, {}), core::Error);  // one env per demo
}

TEST(Track, TheNearestStepIsOneWithAnActionTheFirstOfEquals) {
  // s_0 .. s_2 at 0, 1, 2 (features the same, times 10); a_0, a_1. The final state s_2 has no
  // action, so a query at it finds s_1.
  core::Demo demo;
  demo.observations = (core::MatrixRF(3, 1) << 0, 1, 2).finished();
  demo.features = demo.observations * 10;
  demo.actions = core::MatrixRF::Zero(2, 1);
  double d = -1;
  const float at_end = 2, at_half = 0.5f, near_start = 0.4f;
  EXPECT_EQ(core::nearest_observation(demo, &at_end, &d), 1);
  EXPECT_DOUBLE_EQ(d, 1.0);
  EXPECT_EQ(core::nearest_observation(demo, &at_half), 0);  // equally near s_0 and s_1
  EXPECT_EQ(core::nearest_observation(demo, &near_start, &d), 0);
  EXPECT_NEAR(d, 0.16, 1e-6);
  const float feature_at_end = 20;
  EXPECT_EQ(core::nearest_step(demo, &feature_at_end, &d), 1);
  EXPECT_DOUBLE_EQ(d, 100.0);
}

TEST(Track, EachMatchReadsOnlyItsOwnSpace) {
  // The env at the demo's start (features: step 0) handed the observation of step 2: matching on
  // features plays step 0's action, matching on the observation step 2's.
  std::unique_ptr<envs::TaskSuite> suite;
  const core::DemoSet set = tiny_demos("maze/single/noobs/coord", suite);
  const core::Demo& demo = set.demos.front();
  ASSERT_GE(demo.length(), 3);
  ASSERT_NE(demo.actions.row(0), demo.actions.row(2));
  auto env = suite->make_env();
  envs::Task task;
  task.info = demo.task;
  task.demo = &demo;
  env->reset(task, 1);
  ASSERT_LT((env->features().transpose() - demo.features.row(0)).norm(), 1e-5);
  const core::MatrixRF obs = demo.observations.row(2);
  algos::TrackPolicy by_features, by_observation(algos::TrackOptions{"observation"});
  by_features.set_demos({&demo});
  by_observation.set_demos({&demo});
  EXPECT_EQ(by_features.act(obs, {env.get()}), demo.actions.row(0));
  EXPECT_EQ(by_observation.act(obs, {env.get()}), demo.actions.row(2));
  // An observation of the wrong width is named, not read past its end.
  EXPECT_THROW(by_observation.act(core::MatrixRF::Zero(1, obs.cols() + 1), {env.get()}),
               core::Error);
}

TEST(Track, AnUnknownMatchIsRefusedNamingTheKey) {
  try {
    algos::TrackPolicy policy(algos::TrackOptions{"nearest"});
    ADD_FAILURE() << "accepted track.match=nearest";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "track.match") << e.what();
  }
  itorl::testing::TempDir dir;
  const auto r = itorl::testing::run_itorl(
      "train --run " + dir.file("run") +
      " --set method=track --set suite.name=maze/single/noobs/coord --set suite.preset=tiny"
      " --set track.match=nearest");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("track.match"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"observation\""), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir.file("run") + "/config.json")) << "nothing written for a bad config";
}

TEST(Track, ItorlTrainOnlyEvaluatesItAndEvalReadsTheRun) {
  itorl::testing::TempDir dir;
  const std::string run = dir.file("run");
  const auto r = itorl::testing::run_itorl(
      "train --run " + run +
      " --set method=track --set suite.name=maze/single/noobs/coord --set suite.preset=tiny"
      " --set eval.episodes=20 --set eval.start_offset=0");  // on its demos' exact starts
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("nothing learned"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(run + "/checkpoints")) << "track trains nothing";
  std::ifstream in(run + "/final.json");
  const nlohmann::json final = nlohmann::json::parse(in);
  EXPECT_DOUBLE_EQ(final["seen"]["success"].get<double>(), 1.0) << final.dump();
  EXPECT_TRUE(fs::exists(run + "/eval/0.json"));
  const auto e = itorl::testing::run_itorl("eval --run " + run + " --split seen");
  ASSERT_EQ(e.code, 0) << e.out;
  EXPECT_NE(e.out.find("success 1.000"), std::string::npos) << e.out;
  // The offset sweep: one evaluation per range, the same episodes in each, a JSON and a plot.
  const auto w = itorl::testing::run_itorl("eval --run " + run +
                                           " --split seen --offset-sweep 0:1.2:0.4 --episodes 10");
  ASSERT_EQ(w.code, 0) << w.out;
  std::ifstream sweep_in(run + "/offset_sweep.json");
  const nlohmann::json sweep = nlohmann::json::parse(sweep_in);
  ASSERT_EQ(sweep["offsets"].size(), 4u) << sweep.dump();
  EXPECT_DOUBLE_EQ(sweep["offsets"][0]["seen"]["success"].get<double>(), 1.0);
  // 3 × 0.4 is 1.2000000000000002 in binary; the sweep writes the offset the user meant.
  EXPECT_EQ(sweep["offsets"][3]["start_offset"].get<double>(), 1.2) << sweep.dump();
  EXPECT_TRUE(sweep["offsets"][3]["seen"].contains("skipped_starts"));
  EXPECT_TRUE(fs::exists(run + "/plots/offset_sweep.png"));
  // One offset, its result written where asked.
  const auto o = itorl::testing::run_itorl("eval --run " + run + " --start-offset 1.5 --out " +
                                           dir.file("offset.json"));
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_NE(o.out.find("draws on a wall skipped"), std::string::npos) << o.out;
  std::ifstream offset_in(dir.file("offset.json"));
  const nlohmann::json offset = nlohmann::json::parse(offset_in);
  EXPECT_DOUBLE_EQ(offset["seen"]["start_offset"].get<double>(), 1.5) << offset.dump();
  for (const char* bad : {"2:1:1", "0:4", "0:4:0", "a:b:c", "0:1e9:1e-3"}) {
    const auto e2 = itorl::testing::run_itorl("eval --run " + run + " --offset-sweep " + bad);
    EXPECT_EQ(e2.code, 1) << bad;
    EXPECT_NE(e2.out.find("--offset-sweep"), std::string::npos) << bad << ": " << e2.out;
  }
  EXPECT_EQ(itorl::testing::run_itorl("eval --run " + run + " --start-offset -1").code, 1);
  // `itorl render --run` draws a learned agent: a track run says what to use instead.
  const auto p = itorl::testing::run_itorl("render --run " + run + " --out " + dir.file("p.png"));
  EXPECT_EQ(p.code, 1);
  EXPECT_NE(p.out.find("has no networks"), std::string::npos) << p.out;
}
