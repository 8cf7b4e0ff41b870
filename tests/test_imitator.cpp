// itorl::Imitator, the embedding API: it loads a run folder or an exported policy, encodes a
// demo once and acts as the actor inside itorl does.
#include <gtest/gtest.h>

#include <filesystem>

#include "algos/imitator.h"
#include "algos/policy.h"
#include "algos/policy_file.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "envs/registry.h"
#include "tests/test_support.h"

namespace {
using namespace itorl;
using itorl::testing::run_itorl;
using itorl::testing::TempDir;

// One tiny DAAC run and its exported policy, trained once for the whole file.
class ImitatorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    const auto r = run_itorl(
        "train --run " + run() +
        " --set suite.preset=tiny --set threads=1 --set train.envs=4 --set train.warmup_steps=40"
        " --set train.env_steps=120 --set train.eval_every=0 --set eval.episodes=2"
        " --set sac.batch_size=40 --set actor.embed=16 --set actor.heads=2"
        " --set actor.cross_layers=1 --set actor.encoder_layers=1 --set critic.embed=16"
        " --set critic.heads=2 --set critic.cross_layers=1 --set critic.encoder_layers=1");
    ASSERT_EQ(r.code, 0) << r.out;
    const auto e = run_itorl("export --run " + run() + " --out " + policy());
    ASSERT_EQ(e.code, 0) << e.out;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string run() { return dir_->file("run"); }
  static std::string policy() { return dir_->file("policy"); }
  static TempDir* dir_;
};
TempDir* ImitatorTest::dir_ = nullptr;

TEST_F(ImitatorTest, ActsAsTheActorInsideItorlOnTheSameObservationAndDemo) {
  const core::DemoSet demos = core::read_demo_file(run() + "/demos.h5");
  const auto suite = envs::make_suite(demos.spec, run() + "/demos.h5");
  algos::LoadedPolicy inside = algos::load_policy(run());
  algos::DemoPolicy reference(*inside.actor, algos::action_bounds(suite->spec()));
  for (const std::string& folder : {run(), policy()}) {
    Imitator imitator(folder);
    EXPECT_EQ(imitator.observation_dim(), demos.spec.observation_dim);
    EXPECT_EQ(imitator.action_dim(), demos.spec.action_dim);
    EXPECT_EQ(imitator.suite(), demos.spec.suite);
    EXPECT_EQ(imitator.env_steps(), 120) << folder;
    EXPECT_EQ(imitator.action_low(), suite->spec().action_low);
    int compared = 0;
    for (size_t d = 0; d < 3; ++d) {
      const core::Demo& demo = demos.demos[d];
      imitator.set_demo(demo);
      reference.set_demos({&demo});
      for (Eigen::Index t = 0; t < demo.observations.rows(); t += 3) {
        const Eigen::VectorXf o = demo.observations.row(t).transpose();
        core::MatrixRF obs(1, o.size());
        obs.row(0) = o.transpose();
        const Eigen::VectorXf expected = reference.act(obs, true).row(0).transpose();
        EXPECT_EQ(imitator.act(o), expected) << folder << " demo " << d << " step " << t;
        ++compared;
      }
    }
    EXPECT_GT(compared, 3);
    // A sampled action differs from the deterministic one, and stays inside the bounds.
    const Eigen::VectorXf o = demos.demos[0].observations.row(0).transpose();
    imitator.set_demo(demos.demos[0]);
    const Eigen::VectorXf sampled = imitator.act(o, true);
    EXPECT_NE(sampled, imitator.act(o));
    for (int k = 0; k < imitator.action_dim(); ++k) {
      EXPECT_GE(sampled[k], imitator.action_low()[static_cast<size_t>(k)]);
      EXPECT_LE(sampled[k], imitator.action_high()[static_cast<size_t>(k)]);
    }
  }
}

TEST_F(ImitatorTest, ABatchActsAsEachRowAloneOnItsOwnDemoOrOnTheOneDemoSet) {
  const core::DemoSet demos = core::read_demo_file(run() + "/demos.h5");
  Imitator imitator(policy());
  const std::vector<core::Demo> three(demos.demos.begin(), demos.demos.begin() + 3);
  core::MatrixRF obs(3, demos.spec.observation_dim);
  for (int i = 0; i < 3; ++i) obs.row(i) = three[static_cast<size_t>(i)].observations.row(1);
  // Each row alone, on its own demo.
  core::MatrixRF alone(3, demos.spec.action_dim);
  for (int i = 0; i < 3; ++i) {
    imitator.set_demo(three[static_cast<size_t>(i)]);
    alone.row(i) = imitator.act(obs.row(i).transpose()).transpose();
  }
  imitator.set_demos(three);
  const core::MatrixRF batch = imitator.act_batch(obs);
  ASSERT_EQ(batch.rows(), 3);
  EXPECT_LT((batch - alone).cwiseAbs().maxCoeff(), 1e-5) << "batch\n"
                                                         << batch << "\nalone\n"
                                                         << alone;
  EXPECT_NE(batch.row(0), batch.row(1)) << "rows under other demos act otherwise";
  EXPECT_THROW(imitator.act(obs.row(0).transpose()), core::Error) << "three demos, one row";
  EXPECT_THROW(imitator.act_batch(obs.topRows(2)), core::Error) << "three demos, two rows";
  // One demo set: every row acts under it, and a single act() still works after the batch.
  imitator.set_demo(three[0]);
  const core::MatrixRF shared = imitator.act_batch(obs);
  for (int i = 0; i < 3; ++i) {
    const Eigen::VectorXf one = imitator.act(obs.row(i).transpose());
    EXPECT_LT((shared.row(i).transpose() - one).cwiseAbs().maxCoeff(), 1e-5) << "row " << i;
  }
  EXPECT_THROW(imitator.set_demos({}), core::Error);
}

TEST_F(ImitatorTest, RefusesWhatDoesNotFitWithANamedError) {
  Imitator imitator(run());
  const core::DemoSet demos = core::read_demo_file(run() + "/demos.h5");
  const Eigen::VectorXf o = demos.demos[0].observations.row(0).transpose();
  EXPECT_THROW(imitator.act(o), core::Error);  // no demo yet
  core::Demo narrow = demos.demos[0];
  narrow.observations = narrow.observations.leftCols(3).eval();
  EXPECT_THROW(imitator.set_demo(narrow), core::Error);
  imitator.set_demo(demos.demos[0]);
  EXPECT_THROW(imitator.act(o.head(3)), core::Error);
  Eigen::VectorXf bad = o;
  bad[0] = NAN;
  EXPECT_THROW(imitator.act(bad), core::Error);
  try {
    Imitator missing(dir_->file("nothing"));
    FAIL() << "a missing folder was accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find(dir_->file("nothing")), std::string::npos) << e.what();
  }
  EXPECT_THROW(Imitator(run(), ImitatorOptions{0}), core::Error);
}

}  // namespace
