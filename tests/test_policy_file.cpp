// A trained run's policy exported on its own (itorl export, algos/policy_file.h): it acts as the
// run's checkpoint does, loads as a control expert, and a broken one is refused by name.

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>

#include "algos/policy_file.h"
#include "algos/run_expert.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "envs/control/control_env.h"
#include "envs/control/control_expert.h"
#include "envs/control/control_suite.h"
#include "tests/test_support.h"

using namespace itorl;
using itorl::testing::run_itorl;
using itorl::testing::TempDir;

namespace {

// One tiny plain-SAC run on Reacher (goal revealed), trained once for every case.
class PolicyFile : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    const auto r = run_itorl(
        "train --run " + run() +
        " --set method=sac --set suite.name=control/reacher --set control.reveal_goal=true"
        " --set suite.preset=tiny --set threads=1 --set train.envs=2 --set "
        "train.warmup_steps=40 --set train.env_steps=120 --set train.eval_every=0 --set "
        "eval.episodes=1 --set sac.batch_size=32 --set actor.hidden=16 --set critic.hidden=128");
    ASSERT_EQ(r.code, 0) << r.out;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string run() { return dir_->file("run"); }
  static TempDir* dir_;
};
TempDir* PolicyFile::dir_ = nullptr;

torch::Tensor mean_action(models::Actor& actor, const torch::Tensor& obs) {
  actor.eval();
  c10::InferenceMode guard;
  models::DemoContext context;
  models::DemoBatch batch;
  return actor.forward(obs, context, batch).mean.clone();
}

}  // namespace

TEST_F(PolicyFile, ExportedPolicyActsAsTheRunsCheckpointAndHoldsOnlyTheActor) {
  TempDir out;
  const std::string policy = out.file("policy");
  const auto r = run_itorl("export --run " + run() + " --out " + policy);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(itorl::testing::count_files(policy), 2);  // policy.json, policy.pt
  EXPECT_TRUE(algos::is_policy_folder(policy));
  EXPECT_FALSE(algos::is_policy_folder(run()));
  EXPECT_LT(std::filesystem::file_size(policy + "/policy.pt"),
            std::filesystem::file_size(run() + "/checkpoints/latest.pt") / 4);

  algos::LoadedPolicy from_run = algos::load_policy(run());
  algos::LoadedPolicy exported = algos::load_policy(policy);
  EXPECT_EQ(exported.observation_dim, 10);  // Gymnasium's Reacher observation
  EXPECT_EQ(exported.action_dim, 2);
  EXPECT_EQ(exported.config.at("method"), "sac");
  EXPECT_EQ(exported.config.at("policy").at("env_steps").get<int64_t>(), 120);
  torch::manual_seed(3);
  const torch::Tensor obs = torch::randn({7, 10}) * 3;  // away from the normaliser's mean
  const torch::Tensor a = mean_action(*from_run.actor, obs);
  const torch::Tensor b = mean_action(*exported.actor, obs);
  EXPECT_TRUE(torch::equal(a, b)) << a << b;
  // Only the actor's numbers are written, each once: the trained actor's parameters are views
  // of one buffer holding the critics' too, which a plain Module::save writes whole.
  int64_t floats = 0;
  for (const auto& t : exported.actor->parameters()) floats += t.numel();
  for (const auto& t : exported.actor->buffers()) floats += t.numel();
  EXPECT_LT(std::filesystem::file_size(policy + "/policy.pt"),
            static_cast<uintmax_t>(floats) * 4 + 64 * 1024)
      << floats << " floats";
}

TEST_F(PolicyFile, ARunFolderWithoutCheckpointsActsFromItsKeptPolicy) {
  // A study's committed run: config.json and policy/, no checkpoints, no demos.h5.
  TempDir out;
  const std::string committed = out.file("committed");
  std::filesystem::create_directories(committed);
  std::filesystem::copy_file(run() + "/config.json", committed + "/config.json");
  try {
    algos::load_policy(committed);
    FAIL() << "loaded a run with neither a checkpoint nor a kept policy";
  } catch (const core::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("checkpoints/latest.pt"), std::string::npos) << what;
    EXPECT_NE(what.find(algos::kept_policy_folder(committed)), std::string::npos) << what;
  }
  ASSERT_EQ(
      run_itorl("export --run " + run() + " --out " + algos::kept_policy_folder(committed)).code,
      0);
  algos::LoadedPolicy from_run = algos::load_policy(run());
  algos::LoadedPolicy kept = algos::load_policy(committed);
  EXPECT_EQ(kept.env_steps, 120);
  EXPECT_EQ(kept.config_file, algos::kept_policy_folder(committed) + "/policy.json");
  torch::manual_seed(4);
  const torch::Tensor obs = torch::randn({5, 10}) * 3;
  EXPECT_TRUE(torch::equal(mean_action(*from_run.actor, obs), mean_action(*kept.actor, obs)));
}

TEST_F(PolicyFile, ExportRefusesAFolderInUseAndARunWithoutACheckpoint) {
  TempDir out;
  { std::ofstream(out.file("keep.txt")) << "mine"; }
  auto r = run_itorl("export --run " + run() + " --out " + out.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("not an empty folder"), std::string::npos) << r.out;
  EXPECT_EQ(itorl::testing::count_files(out.path()), 1);  // untouched
  r = run_itorl("export --run " + out.path() + " --out " + out.file("p"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("config.json"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(out.file("p")));
}

TEST_F(PolicyFile, ATruncatedOrMismatchedPolicyIsAnErrorNamingTheFile) {
  TempDir out;
  const std::string policy = out.file("policy");
  ASSERT_EQ(run_itorl("export --run " + run() + " --out " + policy).code, 0);
  // Another size than the weights: the first differing tensor is named.
  std::string json = core::read_file(policy + "/policy.json");
  const std::string hidden = "\"hidden\": 16";
  ASSERT_NE(json.find(hidden), std::string::npos) << json;
  const std::string original = json;
  json.replace(json.find(hidden), hidden.size(), "\"hidden\": 24");
  core::write_file_atomic(policy + "/policy.json", json);
  try {
    algos::load_policy(policy);
    FAIL() << "loaded 16-wide weights into a 24-wide actor";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("policy.pt"), std::string::npos) << e.what();
  }
  core::write_file_atomic(policy + "/policy.json", original);
  std::filesystem::resize_file(policy + "/policy.pt",
                               std::filesystem::file_size(policy + "/policy.pt") / 2);
  try {
    algos::load_policy(policy);
    FAIL() << "loaded a truncated policy";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("policy.pt"), std::string::npos) << e.what();
  }
}

TEST_F(PolicyFile, AControlExpertLoadsFromAPolicyOfItsOwnSuiteOnly) {
  TempDir out;
  const std::string policy = out.file("policy");
  ASSERT_EQ(run_itorl("export --run " + run() + " --out " + policy).code, 0);
  const envs::PolicyExpertRequest reacher =
      envs::control_expert_request(envs::ControlKind::kReacher, policy);
  auto expert = envs::control_policy_expert(algos::load_trained_expert(reacher));
  envs::ControlOptions options;  // the hidden-goal task: the expert still reads the revealed one
  envs::ControlEnv env(envs::ControlKind::kReacher, options, "control/reacher");
  env.reset(envs::Task{}, 5);
  const Eigen::VectorXf a = expert->act(env);
  ASSERT_EQ(a.size(), 2);
  EXPECT_TRUE(a.allFinite());
  EXPECT_LE(a.cwiseAbs().maxCoeff(), 1.0f);  // Reacher's control range
  try {
    algos::load_trained_expert(envs::control_expert_request(envs::ControlKind::kPusher, policy));
    FAIL() << "a Reacher policy loaded as the Pusher expert";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("suite.name"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("policy.json"), std::string::npos) << e.what();
  }
  // What the request asks beyond the suite: the method, the config values, the observation size.
  const auto refused = [&](envs::PolicyExpertRequest r, const std::string& field) {
    try {
      algos::load_trained_expert(r);
      ADD_FAILURE() << "loaded against a request it does not meet: " << field;
    } catch (const core::Error& e) {
      EXPECT_EQ(e.field(), field) << e.what();
    }
  };
  envs::PolicyExpertRequest other = reacher;
  other.method = "trans_bc";
  refused(other, "method");
  other = reacher;
  other.required = {{"control", {{"reacher_tolerance", 0.5}}}};
  other.why = "trained at another tolerance";
  refused(other, "control.reacher_tolerance");
  other = reacher;
  other.spec.observation_dim = 6;  // the hidden-goal observation
  refused(other, "control.pusher_expert");
}

// `itorl eval --run` and `render --run` take an exported policy folder as they take its run:
// the config from policy.json, the demos made again from it (checked against its digest) and
// not written into the folder, which stays its two files.
TEST_F(PolicyFile, EvalAndRenderTakeAnExportedPolicyFolderAndWriteNothingIntoIt) {
  TempDir out;
  const std::string policy = out.file("policy");
  ASSERT_EQ(run_itorl("export --run " + run() + " --out " + policy).code, 0);
  const auto from_run = run_itorl("eval --run " + run() + " --episodes 2");
  ASSERT_EQ(from_run.code, 0) << from_run.out;
  const auto from_policy = run_itorl("eval --run " + policy + " --episodes 2");
  ASSERT_EQ(from_policy.code, 0) << from_policy.out;
  EXPECT_NE(from_policy.out.find("exported policy from 120 env steps"), std::string::npos)
      << from_policy.out;
  EXPECT_NE(from_policy.out.find("as the kept policy records"), std::string::npos)
      << from_policy.out;  // the digest checked
  const auto success = [](const std::string& text) {
    const size_t at = text.find("seen      success");
    return at == std::string::npos ? std::string("none")
                                   : text.substr(at, text.find('\n', at) - at);
  };
  EXPECT_EQ(success(from_policy.out), success(from_run.out));
  const auto drawn =
      run_itorl("render --run " + policy + " --split seen --demo 0 --out " + out.file("e.png"));
  EXPECT_EQ(drawn.code, 0) << drawn.out;
  EXPECT_TRUE(std::filesystem::exists(out.file("e.png")));
  EXPECT_EQ(itorl::testing::count_files(policy), 2) << "nothing written into the policy folder";
}
