// train.keep_best: a run keeps the actor of its best evaluation so far in best/ (a policy
// folder), `itorl eval --best` evaluates it, a resumed run keeps it and a fresh one starts over.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "algos/policy_file.h"
#include "algos/trainer.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "tests/test_support.h"
#include "tests/trainer_fixture.h"

using namespace itorl;
using itorl::testing::run_itorl;
using itorl::testing::TempDir;
namespace fs = std::filesystem;

namespace {

nlohmann::json read_json(const std::string& path) {
  return nlohmann::json::parse(core::read_file(path));
}

// The evaluation keep_best must choose: the highest success on `split`, then the highest
// return, then the earliest.
nlohmann::json best_of(const std::string& run, const std::string& split, int64_t* steps) {
  std::vector<std::pair<int64_t, nlohmann::json>> evals;
  for (const auto& e : fs::directory_iterator(run + "/eval"))
    evals.emplace_back(std::stoll(e.path().stem().string()), read_json(e.path().string()));
  std::sort(evals.begin(), evals.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  nlohmann::json best;
  for (const auto& [at, eval] : evals) {
    const auto& r = eval.at(split);
    if (best.is_null() || r.at("success").get<double>() > best.at("success").get<double>() ||
        (r.at("success").get<double>() == best.at("success").get<double>() &&
         r.at("return").get<double>() > best.at("return").get<double>())) {
      best = r;
      *steps = at;
    }
  }
  return best;
}

// A tiny maze run through the CLI (config.json and demos.h5 written), evaluated every 80 steps.
const std::string kTinyRun =
    " --set suite.preset=tiny --set threads=1 --set train.envs=4 --set train.warmup_steps=40"
    " --set train.env_steps=480 --set train.eval_every=80 --set train.checkpoint_every=0"
    " --set eval.episodes=6 --set eval.envs=3 --set actor.embed=16 --set actor.heads=2"
    " --set actor.encoder_layers=1 --set actor.cross_layers=1 --set actor.feed_forward=16"
    " --set critic.embed=16 --set critic.heads=2 --set critic.encoder_layers=1"
    " --set critic.cross_layers=1 --set critic.feed_forward=16 --set critic.hidden=16"
    " --set sac.batch_size=40 --set replay.min_per_demo=64";

// The tiny training with train.keep_best=seen, to `steps` env steps.
nlohmann::json best_config(int64_t steps) {
  return itorl::testing::tiny_train_config(steps, {"train.keep_best=seen"});
}

// A new run in `run` to `steps` (a checkpoint at its end); its demos.
std::shared_ptr<core::DemoSet> train_with_best(const std::string& run, int64_t steps) {
  const auto set = itorl::testing::config_demos(best_config(steps));
  algos::Trainer first(best_config(steps), set, run);
  first.run();
  return set;
}

// `run` resumed and trained on to `steps`.
void resume_with_best(const std::string& run, const std::shared_ptr<core::DemoSet>& set,
                      int64_t steps) {
  algos::Trainer resumed(best_config(steps), set, run);
  resumed.resume();
  resumed.run();
}

}  // namespace

TEST(BestPolicy, HoldsTheActorOfTheBestEvaluationAndItsEvaluationReproducesThere) {
  TempDir dir;
  const std::string run = dir.file("run");
  const auto r = run_itorl("train --run " + run + kTinyRun + " --set train.keep_best=seen");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("best: seen success"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(run + "/best.new"));
  EXPECT_FALSE(fs::exists(run + "/best.old"));
  ASSERT_TRUE(algos::is_policy_folder(run + "/best")) << r.out;

  int64_t at = -1;
  const nlohmann::json expected = best_of(run, "seen", &at);
  const nlohmann::json policy = read_json(run + "/best/policy.json").at("policy");
  EXPECT_EQ(policy.at("env_steps").get<int64_t>(), at);
  EXPECT_EQ(policy.at("best").at("split"), "seen");
  EXPECT_EQ(policy.at("best").at("success"), expected.at("success"));
  EXPECT_EQ(policy.at("best").at("return"), expected.at("return"));
  // The test's point needs a best before the end (the run is deterministic: this holds or not
  // for good); its actor must then differ from the latest checkpoint's.
  ASSERT_LT(at, 480) << "the last evaluation is the best: choose a run whose best comes earlier";
  const algos::LoadedPolicy best = algos::load_policy(run + "/best"),
                            latest = algos::load_policy(run);
  EXPECT_EQ(best.env_steps, at);
  const auto a = best.actor->parameters(), b = latest.actor->parameters();
  ASSERT_EQ(a.size(), b.size());
  bool differ = false;
  for (size_t i = 0; i < a.size(); ++i) differ = differ || !a[i].equal(b[i]);
  EXPECT_TRUE(differ) << "best/ holds the latest actor, not the one of " << at << " env steps";

  // The kept actor is the one evaluated then: evaluated again, the same episodes, the same rate.
  const auto again =
      run_itorl("eval --run " + run + " --best --split seen --out " + dir.file("best_eval.json"));
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("best policy (best/), from " + std::to_string(at) + " env steps"),
            std::string::npos)
      << again.out;
  const nlohmann::json evaluated = read_json(dir.file("best_eval.json")).at("seen");
  EXPECT_EQ(evaluated.at("success"), expected.at("success"));
  EXPECT_NEAR(evaluated.at("return").get<double>(), expected.at("return").get<double>(), 1e-9);
}

TEST(BestPolicy, EvalBestWithoutOneIsRefusedByName) {
  TempDir dir;
  const std::string run = dir.file("run");
  const auto trained =
      run_itorl("train --run " + run + kTinyRun + " --set train.env_steps=80");  // keep_best off
  ASSERT_EQ(trained.code, 0) << trained.out;
  EXPECT_FALSE(fs::exists(run + "/best"));
  const auto r = run_itorl("eval --run " + run + " --best");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("best: --best: no best policy"), std::string::npos) << r.out;
}

TEST(BestPolicy, AResumedRunKeepsItsBestAFreshOneStartsOverAndAnInterruptedSwapIsUndone) {
  TempDir dir;
  const std::string run = dir.file("run");
  const auto set = train_with_best(run, 160);  // checkpoint at 160
  ASSERT_TRUE(algos::is_policy_folder(run + "/best"));
  // An unbeatable score: a resumed run must compare against what best/ holds.
  nlohmann::json kept = read_json(run + "/best/policy.json");
  const int64_t kept_at = kept["policy"]["env_steps"].get<int64_t>();
  kept["policy"]["best"]["success"] = 2.0;
  core::write_file_atomic(run + "/best/policy.json", kept.dump(2));
  // A crash in the middle of replacing it: the old folder renamed aside, the new one partial.
  fs::rename(run + "/best", run + "/best.old");
  fs::create_directories(run + "/best.new");
  core::write_file_atomic(run + "/best.new/policy.pt", "partial");
  resume_with_best(run, set, 320);
  EXPECT_FALSE(fs::exists(run + "/best.new"));
  EXPECT_FALSE(fs::exists(run + "/best.old"));
  ASSERT_TRUE(algos::is_policy_folder(run + "/best"));
  const nlohmann::json after = read_json(run + "/best/policy.json")["policy"];
  EXPECT_EQ(after["env_steps"].get<int64_t>(), kept_at);
  EXPECT_EQ(after["best"]["success"].get<double>(), 2.0);

  // Started afresh in the same folder (no resume): its own evaluations decide.
  {
    algos::Trainer fresh(best_config(160), set, run);
    fresh.run();
  }
  ASSERT_TRUE(algos::is_policy_folder(run + "/best"));
  EXPECT_LE(read_json(run + "/best/policy.json")["policy"]["best"]["success"].get<double>(), 1.0);
}

TEST(BestPolicy, AnUnknownSplitIsRefusedNamingTrainKeepBest) {
  const auto c = itorl::testing::tiny_train_config(80, {"train.keep_best=best_of_all"});
  try {
    algos::Trainer t(c, itorl::testing::config_demos(c), "");
    FAIL() << "accepted train.keep_best=best_of_all";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "train.keep_best");
    EXPECT_NE(std::string(e.what()).find("expected \"\" (off), seen, new_demo or new_map"),
              std::string::npos)
        << e.what();
  }
}

TEST(BestPolicy, ABestTakenAfterTheResumedCheckpointIsDroppedWithItsRows) {
  // A crash between an evaluation that set best/ and the next checkpoint: the resumed run
  // repeats those steps (their metrics rows are dropped), so that best/ goes as well.
  TempDir dir;
  const std::string run = dir.file("run");
  const auto set = train_with_best(run, 160);  // checkpoint at 160
  nlohmann::json kept = read_json(run + "/best/policy.json");
  kept["policy"]["env_steps"] = 400;  // as if taken after the checkpoint
  kept["policy"]["best"]["success"] = 2.0;
  core::write_file_atomic(run + "/best/policy.json", kept.dump(2));
  resume_with_best(run, set, 320);
  ASSERT_TRUE(algos::is_policy_folder(run + "/best"));
  const nlohmann::json after = read_json(run + "/best/policy.json")["policy"];
  EXPECT_GT(after["env_steps"].get<int64_t>(), 160);  // chosen among the resumed evaluations
  EXPECT_LE(after["best"]["success"].get<double>(), 1.0);
}
