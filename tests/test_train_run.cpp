// experiment::train_run, the library door of a run: driven alone (no command line), with a
// hook of the caller's own in place of the built-in evaluation, and the refusals a caller meets.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "algos/trainer.h"
#include "core/atomic_file.h"
#include "core/demo.h"
#include "core/error.h"
#include "core/file_lock.h"
#include "experiment/config_schema.h"
#include "experiment/train_run.h"
#include "tests/test_support.h"
#include "tests/trainer_fixture.h"

using namespace itorl;
namespace fs = std::filesystem;

namespace {

core::Config tiny(int64_t env_steps, std::vector<std::string> extra = {}) {
  return experiment::load_config("", itorl::testing::tiny_train_sets(env_steps, std::move(extra)));
}

nlohmann::json read_json(const std::string& file) {
  return nlohmann::json::parse(core::read_file(file));
}

// An evaluation of the caller's own: every 80 env steps it asks the trainer it was attached to
// for an evaluation of the actor as it is, and keeps what it saw instead of writing eval/.
class OwnEvaluation : public algos::TrainHook {
 public:
  void attach(algos::Trainer& trainer) override {
    trainer_ = &trainer;
    ++attached;
  }
  void after_iteration(const algos::TrainStatus& status) override {
    if (!algos::crossed(status, 80)) return;
    steps.push_back(status.env_steps);
    evaluations.push_back(trainer_->evaluate());
    demos = trainer_->demos().demos.size();
  }
  void at_end(const algos::TrainStatus& status) override { ends.push_back(status.env_steps); }

  int attached = 0;
  size_t demos = 0;
  std::vector<int64_t> steps, ends;
  std::vector<nlohmann::json> evaluations;

 private:
  algos::Trainer* trainer_ = nullptr;
};

// Counts what the loop shows an added hook.
struct Counting : algos::TrainHook {
  int iterations = 0, ends = 0;
  void after_iteration(const algos::TrainStatus&) override { ++iterations; }
  void at_end(const algos::TrainStatus&) override { ++ends; }
};

}  // namespace

TEST(TrainRun, ARunThroughTheLibraryDoorWithItsOwnEvaluationWritesNoBuiltInEvaluation) {
  itorl::testing::TempDir dir;
  const std::string run = dir.file("run");
  auto own = std::make_shared<OwnEvaluation>();
  auto counting = std::make_shared<Counting>();
  experiment::TrainRunOptions options;
  options.replace[algos::kEvaluationHook] = own;
  options.hooks.push_back(counting);
  const experiment::TrainRunResult result = experiment::train_run(tiny(160), run, options);

  EXPECT_EQ(result.exit_code, 0);
  EXPECT_TRUE(result.finished);
  EXPECT_EQ(result.env_steps, 160);
  EXPECT_TRUE(result.evaluation.empty()) << result.evaluation.dump();
  // The caller's hook ran in the built-in's place, attached once, at every 80 env steps.
  EXPECT_EQ(own->attached, 1);
  EXPECT_EQ(own->steps, (std::vector<int64_t>{80, 160}));
  EXPECT_EQ(own->ends, (std::vector<int64_t>{160}));
  ASSERT_EQ(own->evaluations.size(), 2u);
  for (const auto& e : own->evaluations) {
    ASSERT_TRUE(e.contains("seen")) << e.dump();
    EXPECT_EQ(e["seen"]["episodes"].get<int>(), 3);  // eval.episodes of the tiny config
  }
  EXPECT_GT(own->demos, 0u);
  // The added hook ran after every iteration (4 envs: 40 of them) and once at the end.
  EXPECT_EQ(counting->iterations, 40);
  EXPECT_EQ(counting->ends, 1);
  // The run folder: what the library owns, and nothing of the replaced evaluation.
  EXPECT_TRUE(fs::exists(run + "/config.json"));
  EXPECT_TRUE(fs::exists(run + "/demos.h5"));
  EXPECT_TRUE(fs::exists(run + "/checkpoints/latest.pt"));
  EXPECT_FALSE(fs::exists(run + "/eval"));
  EXPECT_FALSE(fs::exists(run + "/metrics.csv"));
  const nlohmann::json final_json = read_json(run + "/final.json");
  EXPECT_EQ(final_json["env_steps"].get<int64_t>(), 160);
  EXPECT_FALSE(final_json.contains("seen"));
  EXPECT_GT(final_json["parameters"]["actor"].get<int64_t>(), 0);
  EXPECT_EQ(read_json(run + "/config.json"), tiny(160).values());
}

TEST(TrainRun, TheBuiltInEvaluationIsFinalJsonAndAFinishedRunResumedTrainsNothing) {
  itorl::testing::TempDir dir;
  const std::string run = dir.file("run");
  const auto first = experiment::train_run(tiny(160), run);
  ASSERT_TRUE(first.finished);
  ASSERT_TRUE(first.evaluation.contains("seen"));
  EXPECT_TRUE(fs::exists(run + "/eval/80.json"));
  EXPECT_TRUE(fs::exists(run + "/eval/160.json"));
  EXPECT_TRUE(fs::exists(run + "/metrics.csv"));
  const std::string final_text = core::read_file(run + "/final.json");
  const std::string metrics_text = core::read_file(run + "/metrics.csv");
  const nlohmann::json final_json = nlohmann::json::parse(final_text);
  EXPECT_EQ(final_json["seen"], first.evaluation["seen"]);
  EXPECT_EQ(final_json["env_steps"].get<int64_t>(), 160);

  experiment::TrainRunOptions resume;
  resume.resume = true;
  const auto again =
      experiment::train_run(experiment::load_run_config(run + "/config.json", {}), run, resume);
  EXPECT_TRUE(again.finished);
  EXPECT_EQ(again.env_steps, 160);
  EXPECT_EQ(again.evaluation["seen"], first.evaluation["seen"]);
  // Nothing trained or written: a second final evaluation would add a metrics row.
  EXPECT_EQ(core::read_file(run + "/metrics.csv"), metrics_text);
  EXPECT_EQ(core::read_file(run + "/final.json"), final_text);
  EXPECT_FALSE(again.evaluation.contains("parameters"));
}

TEST(TrainRun, DroppingTheCheckpointLeavesNothingToResume) {
  itorl::testing::TempDir dir;
  const std::string run = dir.file("run");
  experiment::TrainRunOptions options;
  options.replace[algos::kCheckpointHook] = nullptr;
  const auto result = experiment::train_run(tiny(80), run, options);
  EXPECT_TRUE(result.finished);
  EXPECT_TRUE(fs::exists(run + "/final.json"));
  EXPECT_FALSE(fs::exists(run + "/checkpoints/latest.pt"));
}

TEST(TrainRun, AnUnknownBuiltInHookIsRefusedNamingTheThreeBeforeAnythingIsWritten) {
  itorl::testing::TempDir dir;
  experiment::TrainRunOptions options;
  options.replace["evaluate"] = std::make_shared<Counting>();
  try {
    experiment::train_run(tiny(80), dir.file("run"), options);
    FAIL() << "an unknown hook name was accepted";
  } catch (const core::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'evaluate'"), std::string::npos) << what;
    EXPECT_NE(what.find("evaluation, checkpoint and progress"), std::string::npos) << what;
  }
  EXPECT_FALSE(fs::exists(dir.file("run")));
}

TEST(TrainRun, ANewRunWhereACheckpointIsIsRefused) {
  itorl::testing::TempDir dir;
  const std::string run = dir.file("run");
  ASSERT_TRUE(experiment::train_run(tiny(80), run).finished);
  try {
    experiment::train_run(tiny(80), run);
    FAIL() << "a new run over a checkpoint was accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("has a checkpoint"), std::string::npos) << e.what();
  }
}

TEST(TrainRun, RanksWithoutALauncherOrWithTheCallersHooksAreRefusedBeforeAnyTraining) {
  ASSERT_EQ(std::getenv("WORLD_SIZE"), nullptr) << "run this test outside a group of ranks";
  itorl::testing::TempDir dir;
  const std::string run = dir.file("run");
  try {
    experiment::train_run(tiny(80, {"ranks=2"}), run);
    FAIL() << "ranks=2 without a launcher was accepted";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "ranks");
    EXPECT_NE(std::string(e.what()).find("torchrun"), std::string::npos) << e.what();
  }
  experiment::TrainRunOptions options;
  int launched = 0;
  // The ranks started run while this process holds the folder's lock.
  options.launch_ranks = [&](int n) {
    EXPECT_EQ(n, 2);
    EXPECT_TRUE(core::FileLock::held_by_other(run + "/.train.lock"));
    return ++launched, 0;
  };
  options.hooks.push_back(std::make_shared<Counting>());
  try {
    experiment::train_run(tiny(80, {"ranks=2"}), run, options);
    FAIL() << "hooks with ranks started here were accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("hooks"), std::string::npos) << e.what();
  }
  EXPECT_EQ(launched, 0);
  EXPECT_FALSE(fs::exists(run));
  // Without hooks the launcher is what runs the ranks.
  options.hooks.clear();
  const auto launched_run = experiment::train_run(tiny(80, {"ranks=2"}), run, options);
  EXPECT_EQ(launched, 1);
  EXPECT_EQ(launched_run.exit_code, 0);
  EXPECT_FALSE(fs::exists(run + "/final.json"));
}

TEST(TrainRun, AReplacedEvaluationWithKeepBestOrAMethodThatTrainsNothingIsRefused) {
  itorl::testing::TempDir dir;
  experiment::TrainRunOptions options;
  options.replace[algos::kEvaluationHook] = std::make_shared<Counting>();
  try {
    experiment::train_run(tiny(80, {"train.keep_best=seen"}), dir.file("best"), options);
    FAIL() << "keep_best without the built-in evaluation was accepted";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "train.keep_best");
  }
  try {
    experiment::train_run(experiment::load_config("", {"suite.preset=tiny", "method=track"}),
                          dir.file("track"), options);
    FAIL() << "hooks for a method that trains nothing were accepted";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "method");
  }
  options.replace.clear();
  options.sitting_minutes = 0.0;
  EXPECT_THROW(experiment::train_run(tiny(80), dir.file("minutes"), options), core::Error);
  EXPECT_FALSE(fs::exists(dir.file("best")));
  EXPECT_FALSE(fs::exists(dir.file("track")));
  EXPECT_FALSE(fs::exists(dir.file("minutes")));
}

TEST(TrainRun, TheSummaryNamesFailuresInTheEnvsWordAndReadsOldFilesAsDead) {
  const auto printed = [](const nlohmann::json& eval) {
    ::testing::internal::CaptureStdout();
    experiment::print_evaluation(eval);
    return ::testing::internal::GetCapturedStdout();
  };
  const nlohmann::json split = {{"success", 0.5}, {"success_se", 0.1}, {"episodes", 4},
                                {"length", 9.0},  {"dropped", 1},      {"time_limit", 1}};
  const std::string now = printed({{"failure", "dropped"}, {"seen", split}});
  EXPECT_NE(now.find("1 dropped, 1 out of time"), std::string::npos) << now;
  // A file from before the word was written counted the maze's failures under "dead".
  nlohmann::json old_split = split;
  old_split.erase("dropped");
  old_split["dead"] = 3;
  const std::string old = printed({{"seen", old_split}});
  EXPECT_NE(old.find("3 dead, 1 out of time"), std::string::npos) << old;
}
