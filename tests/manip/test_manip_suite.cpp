// The manipulation suites: every scripted expert succeeds on at least 95 % of the tasks drawn,
// generation is a pure function of the seed and reports the experts' rates, the multi suite mixes
// the three tasks with one state size, and the world at execution differs from the demo's.

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rng.h"
#include "envs/manip/manip_expert.h"
#include "envs/manip/manip_suite.h"
#include "envs/registry.h"

using namespace itorl;
using envs::ManipKind;

namespace {

envs::ManipSuite suite(const std::string& name, int train = 3, int held_out = 2) {
  envs::SuiteOptions o;
  o.name = name;
  o.maps = 1;
  o.train_demos_per_map = train;
  o.new_demos_per_map = held_out;
  return envs::ManipSuite(o, envs::ManipOptions{});
}

}  // namespace

TEST(ManipSuite, EveryExpertSucceedsOnAtLeast95PercentOfItsTasks) {
  const auto s = suite("manip/multi");
  envs::ManipEnv env(envs::ManipOptions{}, s.name());
  for (const ManipKind kind : s.kinds()) {
    core::Rng rng(7 + static_cast<uint64_t>(kind));
    const int tasks = 40;
    int ok = 0, steps = 0;
    for (int i = 0; i < tasks; ++i) {
      core::Demo demo;
      if (s.record_expert(env, s.draw_task(kind, rng), &demo)) {
        ++ok;
        steps += demo.length();
      }
    }
    EXPECT_GE(ok, 38) << envs::manip_kind_name(kind) << ": " << ok << " of " << tasks;
    if (ok > 0)
      std::printf("%s expert: %d of %d, %.0f steps on average\n", envs::manip_kind_name(kind), ok,
                  tasks, static_cast<double>(steps) / ok);
  }
}

TEST(ManipSuite, GenerationIsAPureFunctionOfTheSeedAndReportsTheExpertsRates) {
  const auto s = suite("manip/grasp");
  const core::DemoSet a = s.generate(3, nullptr), b = s.generate(3, nullptr),
                      c = s.generate(4, nullptr);
  ASSERT_EQ(a.demos.size(), 5u);
  EXPECT_EQ(a.indices(core::kSplitTrain).size(), 3u);
  EXPECT_EQ(a.indices(core::kSplitNewDemo).size(), 2u);
  for (size_t i = 0; i < a.demos.size(); ++i) {
    EXPECT_EQ(a.demos[i].observations, b.demos[i].observations);
    EXPECT_EQ(a.demos[i].env_states, b.demos[i].env_states);
  }
  EXPECT_NE(a.demos[0].task.start, c.demos[0].task.start);
  ASSERT_EQ(a.notes.size(), 1u);
  EXPECT_NE(a.notes[0].find("grasp expert"), std::string::npos) << a.notes[0];
  a.validate("generated");
  // Every demo starts with the fingers open and carries its world state at every step.
  for (const core::Demo& d : a.demos) {
    EXPECT_EQ(d.env_states.rows(), d.length() + 1);
    EXPECT_NEAR(d.observations(0, 12), envs::ManipWorld::kFingerOpen, 1e-6);
  }
}

TEST(ManipSuite, MultiMixesTheThreeTasksWithOneStateSize) {
  const auto multi = suite("manip/multi", 6, 3), grasp = suite("manip/grasp");
  EXPECT_TRUE(envs::same_spec(multi.spec(), grasp.spec()));
  const core::DemoSet set = multi.generate(1, nullptr);
  int kinds[3] = {0, 0, 0};
  for (const int i : set.indices(core::kSplitTrain))
    ++kinds[static_cast<int>(envs::manip_goal(set.demos[static_cast<size_t>(i)].task, 3).kind)];
  EXPECT_EQ(kinds[0], 2);
  EXPECT_EQ(kinds[1], 2);
  EXPECT_EQ(kinds[2], 2);
  EXPECT_EQ(set.notes.size(), 3u);
}

TEST(ManipSuite, TheWorldAtExecutionDiffersFromTheDemosAndIsDrawnFromTheSeed) {
  const auto s = suite("manip/grasp");
  const core::DemoSet set = s.generate(5, nullptr);
  const core::Demo& demo = set.demos[0];
  envs::ManipEnv env(envs::ManipOptions{}, s.name());
  envs::Task recorded;
  recorded.info = demo.task;
  const Eigen::VectorXf as_recorded = env.reset(recorded, 1);
  EXPECT_LT((as_recorded - demo.observations.row(0).transpose()).cwiseAbs().maxCoeff(), 1e-6);
  envs::Task executed = recorded;
  executed.demo = &demo;
  const Eigen::VectorXf a = env.reset(executed, 1), b = env.reset(executed, 1),
                        c = env.reset(executed, 2);
  EXPECT_EQ(a, b);
  EXPECT_GT((a - as_recorded).cwiseAbs().maxCoeff(), 1e-4) << "objects were not displaced";
  EXPECT_GT((a - c).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_EQ(a.head<3>(), as_recorded.head<3>()) << "the palm starts where the demo's did";
}

TEST(ManipSuite, BadOptionsAndTasksAreRefusedNamingTheKey) {
  envs::ManipOptions o;
  o.step = 0.5;
  try {
    envs::validate(o);
    FAIL();
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("manip.step"), std::string::npos) << e.what();
  }
  envs::ManipEnv env{envs::ManipOptions{}};
  envs::Task t;
  t.info.start = {0, 0, 0.1};
  t.info.goal = {0, 0, 0.1, 0, 0};
  EXPECT_THROW(env.reset(t, 0), core::Error);  // a start without the objects
  t.info.start = {0, 0, 0.1, 0.1, 0.1, -0.1, -0.1, 0.1, -0.1};
  t.info.goal = {0, 0, 0.1, 7, 0};
  EXPECT_THROW(env.reset(t, 0), core::Error);  // an unknown kind
}

TEST(ManipSuite, TheDomainIsRegisteredWithItsFourSuitesAndPresets) {
  for (const char* name : {"manip/grasp", "manip/stack", "manip/collect", "manip/multi"}) {
    EXPECT_TRUE(envs::is_suite(name)) << name;
    const auto paper = envs::suite_preset(name, "paper");
    EXPECT_EQ(paper["suite"]["train_demos_per_map"], 60) << name;
    EXPECT_EQ(paper["suite"]["new_demos_per_map"], 240) << name;
  }
  const auto s = envs::make_preset_suite("manip/stack", "tiny");
  EXPECT_EQ(s->spec().action_dim, 4);
  EXPECT_EQ(s->spec().observation_dim, 14);
}
