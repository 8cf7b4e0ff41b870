// itorl suite: runs methods × tasks × seeds, skips finished runs, resumes interrupted ones, and
// writes the table and the curves.

#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <tuple>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "core/file_lock.h"
#include "core/metrics.h"
#include "tests/test_support.h"
#include "tools/study_file.h"
#include "tools/study_report.h"

using itorl::testing::run_itorl;
using itorl::testing::TempDir;
namespace fs = std::filesystem;

namespace {

std::string suite_json(const std::string& out) {
  return R"({
  "name": "t",
  "out": ")" +
         out + R"(",
  "methods": ["daac", "trans_bc"],
  "tasks": ["maze/single/noobs/coord"],
  "seeds": [1, 2],
  "parallel": 2,
  "config": {"suite": {"preset": "tiny"}, "threads": 1,
             "train": {"envs": 4, "warmup_steps": 40, "env_steps": 120, "eval_every": 80},
             "eval": {"episodes": 2, "envs": 2}, "sac": {"batch_size": 40}},
  "method_config": {
    "daac": {"actor": {"embed": 16, "heads": 2, "encoder_layers": 1, "cross_layers": 1},
             "critic": {"embed": 16, "heads": 2, "encoder_layers": 1, "cross_layers": 1}},
    "trans_bc": {"actor": {"embed": 16, "heads": 2, "encoder_layers": 1, "decoder_layers": 1}}
  }
})";
}

// A suite whose runs train until stopped (each for at most 0.3 minutes in all), started in the
// background with its output in `log`; returns its pid.
pid_t start_long_suite(const std::string& out, const std::string& file, const std::string& log) {
  std::string json = suite_json(out);
  json.replace(json.find("\"env_steps\": 120"), 16,
               "\"env_steps\": 100000000, \"max_minutes\": 0.3");
  itorl::core::write_file_atomic(file, json);
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    execl(ITORL_EXE, "itorl", "suite", file.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

}  // namespace

TEST(Suite, RunsTabulatesAndResumesWithoutRerunningFinishedRuns) {
  TempDir dir;
  const std::string out = dir.file("out"), file = dir.file("s.json");
  itorl::core::write_file_atomic(file, suite_json(out));
  auto r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(count(r.out, "finished daac"), 2) << r.out;
  EXPECT_EQ(count(r.out, "finished trans_bc"), 2) << r.out;
  const std::string seed1 = out + "/maze_single_noobs_coord/daac/seed1";
  EXPECT_TRUE(fs::exists(seed1 + "/final.json"));
  const std::string table = itorl::core::read_file(out + "/table.md");
  EXPECT_NE(table.find("| daac |"), std::string::npos) << table;
  EXPECT_NE(table.find("| trans_bc |"), std::string::npos) << table;
  EXPECT_NE(table.find("single/noobs/coord new_demo"), std::string::npos) << table;
  EXPECT_NE(table.find("±"), std::string::npos) << table;
  const std::string csv = itorl::core::read_file(out + "/table.csv");
  EXPECT_EQ(count(csv, "\n"), 1 + 2 * 2) << csv;  // header + 2 methods × 2 splits
  // The table's numbers are the mean and sample std of the runs' final evaluations.
  double v[2];
  for (int seed = 1; seed <= 2; ++seed) {
    std::ifstream in(out + "/maze_single_noobs_coord/daac/seed" + std::to_string(seed) +
                     "/final.json");
    v[seed - 1] = nlohmann::json::parse(in)["seen"]["success"].get<double>();
  }
  char expected[128];
  std::snprintf(expected, sizeof expected, "maze/single/noobs/coord,daac,seen,%.4f,%.4f,2",
                (v[0] + v[1]) / 2, std::fabs(v[0] - v[1]) / std::sqrt(2.0));
  EXPECT_NE(csv.find(expected), std::string::npos) << expected << "\n" << csv;
  // table.md shows the standard error over the seeds (std / √2), as the study page does.
  std::snprintf(expected, sizeof expected, "%.2f ± %.2f", (v[0] + v[1]) / 2,
                std::fabs(v[0] - v[1]) / 2);
  EXPECT_NE(table.find(expected), std::string::npos) << expected << "\n" << table;
  EXPECT_NE(table.find("mean ± standard error over 2 seeds"), std::string::npos) << table;
  EXPECT_TRUE(fs::exists(out + "/plots/maze_single_noobs_coord.png"));
  // runs.csv: one row per finished run, its final evaluation beside its budget.
  const std::string runs = itorl::core::read_file(out + "/runs.csv");
  EXPECT_EQ(count(runs, "\n"), 1 + 4) << runs;
  const size_t row = runs.find("maze/single/noobs/coord,daac,2,");
  ASSERT_NE(row, std::string::npos) << runs;
  char seen[32];
  std::snprintf(seen, sizeof seen, ",%.4f,", v[1]);
  EXPECT_NE(runs.substr(row, runs.find('\n', row) - row).find(seen), std::string::npos) << runs;
  // Each row ends with the episodes behind its rates (final.json's), to weigh them by; a split
  // the task lacks (new_map of a single-map task) is empty.
  EXPECT_EQ(runs.substr(0, runs.find('\n')),
            "task,method,seed,env_steps,updates,minutes,seen,new_demo,new_map,seen_episodes,"
            "new_demo_episodes,new_map_episodes");
  {
    std::ifstream in(out + "/maze_single_noobs_coord/daac/seed2/final.json");
    const nlohmann::json f = nlohmann::json::parse(in);
    const std::string line = runs.substr(row, runs.find('\n', row) - row);
    const std::string tail = "," + std::to_string(f["seen"]["episodes"].get<int>()) + "," +
                             std::to_string(f["new_demo"]["episodes"].get<int>()) + ",";
    ASSERT_GE(line.size(), tail.size());
    EXPECT_EQ(line.substr(line.size() - tail.size()), tail) << runs;
  }

  // Again: nothing to run, nothing rerun.
  const auto stamp = fs::last_write_time(seed1 + "/final.json");
  r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("4 finished, 0 to run"), std::string::npos) << r.out;
  EXPECT_EQ(fs::last_write_time(seed1 + "/final.json"), stamp);

  // An interrupted run (checkpoint, no final.json) is resumed, and only it.
  fs::remove(seed1 + "/final.json");
  r = run_itorl("suite " + file + " --list");
  EXPECT_NE(r.out.find("resume    " + seed1), std::string::npos) << r.out;
  // It says how far the run got, by its metrics.csv's last row, against its own budget (the
  // suite's 120 env steps): what is left is what a sitting must find time for.
  {
    const itorl::core::MetricsTable m = itorl::core::read_metrics_csv(seed1 + "/metrics.csv");
    char logged[96];
    std::snprintf(logged, sizeof logged, "(logged %.0f of 120 env steps, %.1f min)",
                  m.column("env_steps").back(), m.column("elapsed_s").back() / 60);
    EXPECT_NE(r.out.find("resume    " + seed1 + "  " + logged), std::string::npos) << logged << "\n"
                                                                                   << r.out;
  }
  r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("3 finished, 1 to run"), std::string::npos) << r.out;
  EXPECT_EQ(count(r.out, "resume daac"), 1) << r.out;
  EXPECT_NE(r.out.find("resume daac maze/single/noobs/coord seed 1 (logged "), std::string::npos)
      << r.out;
  EXPECT_TRUE(fs::exists(seed1 + "/final.json"));

  // The suite file edited after its runs started: they keep their own config, and say so.
  std::string edited = suite_json(out);
  edited.replace(edited.find("\"episodes\": 2"), 13, "\"episodes\": 3");
  itorl::core::write_file_atomic(file, edited);
  r = run_itorl("suite " + file + " --list");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(count(r.out, "warning: "), 4) << r.out;
  EXPECT_NE(r.out.find("it keeps its own; delete the folder to rerun it"), std::string::npos);
  EXPECT_EQ(count(r.out, "eval.episodes: 2 in the run, 3 now"), 4) << r.out;

  // An edit that resolves to the same configs (a key set to the value the runs had by
  // default) is no change: a run copied in from another study that resolves the same is kept.
  edited = suite_json(out);
  edited.replace(edited.find("\"episodes\": 2"), 13, "\"episodes\": 2, \"seed\": 12345");
  itorl::core::write_file_atomic(file, edited);
  r = run_itorl("suite " + file + " --list");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(count(r.out, "warning: "), 0) << r.out;

  // A run that ran with another value for a key the study file never sets (a preset or a
  // default changed since) is noticed too; a key the run predates is not, while the study
  // leaves it at its default.
  nlohmann::json cfg = nlohmann::json::parse(itorl::core::read_file(seed1 + "/config.json"));
  ASSERT_EQ(cfg["maze"]["goal_radius"], 0.5);
  cfg["maze"]["goal_radius"] = 0.6;
  cfg["reward"].erase("variant");
  itorl::core::write_file_atomic(seed1 + "/config.json", cfg.dump(2));
  r = run_itorl("suite " + file + " --list");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(count(r.out, "warning: "), 1) << r.out;
  EXPECT_NE(r.out.find("maze.goal_radius: 0.6 in the run, 0.5 now"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("reward.variant"), std::string::npos) << r.out;
  // ...until the study sets it to another value: the run ran with its default.
  edited.replace(edited.find("\"threads\": 1"), 12,
                 "\"threads\": 1, \"reward\": {\"variant\": \"reference\"}");
  itorl::core::write_file_atomic(file, edited);
  r = run_itorl("suite " + file + " --list");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(count(r.out, "warning: "), 4) << r.out;
  EXPECT_EQ(count(r.out, "reward.variant: \"paper\" in the run, \"reference\" now"), 4) << r.out;
}

TEST(Suite, BadSuiteFileIsRefusedBeforeAnyRunStarts) {
  TempDir dir;
  const std::string file = dir.file("s.json");
  struct Case {
    std::string from, to, says;
  };
  const Case cases[] = {
      {"\"trans_bc\"]", "\"trans_cb\"]", "unknown method 'trans_cb'"},
      // A config key that does not exist fails for every run before the first starts.
      {"\"threads\"", "\"thread\"", "threads"},  // the nearest key
      // The same seed twice would make two runs share one folder.
      {"[1, 2]", "[1, 1]", "seeds: lists the same entry twice"},
      // Numbers as written: -1 is not seed 2^64 - 1, nor 1.5 seed 1, nor 2.7 runs at a time 2.
      {"[1, 2]", "[-1, 2]", "seeds: expected non-negative integers, got -1"},
      {"[1, 2]", "[1.5, 2]", "seeds: expected non-negative integers"},
      {"\"parallel\": 2", "\"parallel\": 2.7",
       "parallel: expected an integer from 1 to 256, got 2.7"},
      {"\"parallel\": 2", "\"parallel\": 2, \"keep_policy\": \"yes\"",
       "keep_policy: expected true or false, got \"yes\""},
      {"\"config\": {\"suite\": {\"preset\": \"tiny\"}", "\"config\": {\"suite\": \"tiny\"",
       "config.suite: expected an object"},
      {"\"threads\": 1,", "\"threads\": 1, \"seed\": 7,",
       "config.seed: set by the suite for each run: list it in `seeds`"},
      // What only building the networks tells fails before any run too: 3 heads cannot split
      // 16; the error names the run.
      {"\"heads\": 2", "\"heads\": 3",
       "actor.heads: run " + dir.file("out/maze_single_noobs_coord/daac/seed1") +
           ": (da) the embedding dimension 16 must be a multiple of the number of heads 3"},
      // A plugin path is the suite file's (each run's config lives in its own folder): the
      // error names the library where the suite file says it is.
      {"\"threads\": 1,", "\"threads\": 1, \"plugins\": [\"libnone.so\"],", dir.file("libnone.so")},
  };
  for (const Case& c : cases)
    for (const char* args : {"", " --list"}) {
      std::string json = suite_json(dir.file("out"));
      ASSERT_NE(json.find(c.from), std::string::npos) << c.from;
      json.replace(json.find(c.from), c.from.size(), c.to);
      itorl::core::write_file_atomic(file, json);
      const auto r = run_itorl("suite " + file + args);
      EXPECT_EQ(r.code, 1) << c.to << args << "\n" << r.out;
      EXPECT_NE(r.out.find("s.json"), std::string::npos) << r.out;
      EXPECT_NE(r.out.find(c.says), std::string::npos) << c.to << args << "\n" << r.out;
      EXPECT_EQ(r.out.find("internal error"), std::string::npos) << r.out;
      EXPECT_FALSE(fs::exists(dir.file("out"))) << c.to;  // refused before writing anything
    }
}

// keep_policy: a finished run keeps its actor in policy/, so that on a machine without its
// checkpoints and demos.h5 (a fresh clone: neither is committed) `itorl eval --run` evaluates it
// again, on demos made again from its config and checked against the policy's digest.
TEST(Suite, AKeptPolicyEvaluatesACommittedRunWithoutItsCheckpointsOrDemos) {
  TempDir dir;
  const std::string out = dir.file("out"), file = dir.file("s.json");
  std::string json = suite_json(out);
  const auto set = [&](const std::string& from, const std::string& to) {
    ASSERT_NE(json.find(from), std::string::npos) << from;
    json.replace(json.find(from), from.size(), to);
  };
  set("[1, 2]", "[1]");
  set("\"parallel\": 2", "\"parallel\": 1, \"keep_policy\": true");
  itorl::core::write_file_atomic(file, json);
  auto r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string run = out + "/maze_single_noobs_coord/daac/seed1";
  EXPECT_NE(r.out.find("kept the policy of " + run + ": " + run + "/policy ("), std::string::npos)
      << r.out;
  ASSERT_TRUE(fs::exists(run + "/policy/policy.json"));
  EXPECT_TRUE(fs::exists(run + "/policy/policy.pt"));
  const std::string digest =
      itorl::core::demo_digest(itorl::core::read_demo_file(run + "/demos.h5"));
  nlohmann::json policy =
      nlohmann::json::parse(itorl::core::read_file(run + "/policy/policy.json"));
  EXPECT_EQ(policy["policy"]["demos_digest"], digest);
  for (const auto& e : fs::directory_iterator(run))  // no temporary left beside it
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();

  // Kept once: the next call exports nothing, unless policy/ is gone (a run that finished
  // before the study kept policies): then it keeps it at the start.
  r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("kept the policy"), std::string::npos) << r.out;
  fs::remove_all(run + "/policy");
  r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("kept the policy of " + run), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2 finished, 0 to run"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("kept the policy of " + out + "/maze_single_noobs_coord/trans_bc"),
            std::string::npos)
      << r.out;

  // What a fresh clone has: no checkpoints, no demos.h5. The evaluation is the run's own.
  fs::remove_all(run + "/checkpoints");
  fs::remove(run + "/demos.h5");
  r = run_itorl("eval --run " + run + " --out " + dir.file("eval.json"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("generating them again"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("digest " + digest + " (as the kept policy records)"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("kept policy (policy/) from"), std::string::npos) << r.out;
  const nlohmann::json eval = nlohmann::json::parse(itorl::core::read_file(dir.file("eval.json")));
  const nlohmann::json final_eval =
      nlohmann::json::parse(itorl::core::read_file(run + "/final.json"));
  for (const char* split : {"seen", "new_demo"}) {
    ASSERT_TRUE(final_eval.contains(split)) << final_eval.dump();
    EXPECT_EQ(eval[split]["success"], final_eval[split]["success"]) << split;
    EXPECT_EQ(eval[split]["return"], final_eval[split]["return"]) << split;
    EXPECT_EQ(eval[split]["length"], final_eval[split]["length"]) << split;
  }
  EXPECT_EQ(eval["env_steps"], final_eval["env_steps"]);
  EXPECT_EQ(itorl::core::demo_digest(itorl::core::read_demo_file(run + "/demos.h5")),
            digest);  // kept for next time

  // Demos made again that are not those the policy trained on are refused, naming the field.
  policy["policy"]["demos_digest"] = "0123456789abcdef";
  itorl::core::write_file_atomic(run + "/policy/policy.json", policy.dump(2));
  fs::remove(run + "/demos.h5");
  r = run_itorl("eval --run " + run);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("policy.json: policy.demos_digest: the run trained on demos of digest "
                       "0123456789abcdef"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("internal error"), std::string::npos) << r.out;

  // No checkpoint and no kept policy: the error says where a policy is kept.
  fs::remove_all(run + "/policy");
  r = run_itorl("eval --run " + run);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("no kept policy (" + run + "/policy"), std::string::npos) << r.out;
}

// task_config: a task's own overrides, over the study's config and under the method's, so one
// study holds tasks of different sizes; a task it does not list is refused.
TEST(Suite, TaskConfigGivesEachTaskItsOwnSizesUnderTheMethodsOverrides) {
  TempDir dir;
  std::string json = suite_json(dir.file("out"));
  json.replace(json.find("\"tasks\": [\"maze/single/noobs/coord\"]"), 36,
               "\"tasks\": [\"maze/single/noobs/coord\", \"maze/multi/noobs/coord\"]");
  json.replace(json.find("\"method_config\""), 15,
               "\"task_config\": {\"maze/multi/noobs/coord\": {\"suite\": {\"maps\": 5}, "
               "\"actor\": {\"embed\": 32}}},\n  \"method_config\"");
  const std::string file = dir.file("t.json");
  itorl::core::write_file_atomic(file, json);
  const auto study = itorl::tools::read_study(file);
  const auto runs = itorl::tools::expand(study, file);
  int checked = 0;
  for (const auto& r : runs) {
    if (r.method != "daac") continue;
    const bool multi = r.task == "maze/multi/noobs/coord";
    EXPECT_EQ(r.resolved["suite"]["maps"].get<int>(), multi ? 5 : 1) << r.task;
    EXPECT_EQ(r.resolved["suite"]["preset"], "tiny") << r.task;  // the study's config still
    EXPECT_EQ(r.resolved["actor"]["embed"], 16) << "the method's overrides come last";
    ++checked;
  }
  EXPECT_EQ(checked, 4);  // 2 tasks x 2 seeds
  std::string unknown = json;
  unknown.replace(unknown.find("\"task_config\": {\"maze/multi/noobs/coord\""), 40,
                  "\"task_config\": {\"maze/multi/obs/coord\"");
  itorl::core::write_file_atomic(file, unknown);
  try {
    itorl::tools::read_study(file);
    FAIL() << "a task_config for an unlisted task was accepted";
  } catch (const itorl::core::Error& e) {
    EXPECT_EQ(e.field(), "task_config.maze/multi/obs/coord") << e.what();
  }
}

// A variant is a method with one factor changed: its runs get the study's config, its method's
// method_config and then its own overrides, in a folder and a table row of its own.
TEST(Suite, AVariantRunsItsMethodWithItsOverridesInARowOfItsOwn) {
  TempDir dir;
  std::string json = suite_json(dir.file("out"));
  json.replace(json.find("\"methods\": [\"daac\", \"trans_bc\"]"), 31,
               "\"methods\": [\"daac\", \"daac_dropout\", \"trans_bc\"]");
  json.replace(json.find("\"seeds\": [1, 2]"), 15, "\"seeds\": [1]");
  json.replace(json.find("\"method_config\""), 15,
               "\"variants\": {\"daac_dropout\": {\"method\": \"daac\", \"actor\": {\"dropout\": "
               "0.3}}},\n  \"method_config\"");
  const std::string file = dir.file("v.json");
  itorl::core::write_file_atomic(file, json);
  const auto r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  auto config = [&](const std::string& row) {
    std::ifstream in(dir.file("out/maze_single_noobs_coord/" + row + "/seed1/config.json"));
    return nlohmann::json::parse(in);
  };
  const nlohmann::json base = config("daac"), variant = config("daac_dropout");
  EXPECT_EQ(variant["method"], "daac");
  EXPECT_DOUBLE_EQ(variant["actor"]["dropout"].get<double>(), 0.3);
  EXPECT_DOUBLE_EQ(base["actor"]["dropout"].get<double>(), 0.0);  // the DA actor's tiny size
  EXPECT_EQ(variant["actor"]["embed"], 16);  // daac's method_config applies to its variant
  EXPECT_EQ(variant["critic"], base["critic"]);
  std::ifstream table(dir.file("out/table.md"));
  const std::string md((std::istreambuf_iterator<char>(table)), std::istreambuf_iterator<char>());
  EXPECT_NE(md.find("| daac_dropout |"), std::string::npos) << md;

  // A variant must name a method and must not take a method's name; an unknown entry of
  // `methods` is neither.
  const std::pair<std::string, std::string> bad[] = {
      {"{\"daac_dropout\": {\"actor\": {}}}", "variants.daac_dropout: expected an object naming"},
      {"{\"daac\": {\"method\": \"daac\"}}", "variants.daac: is a method's name"},
      {"{\"daac_dropout\": {\"method\": \"daacc\"}}", "variants.daac_dropout.method"},
      {"{\"daac_dropout\": {\"method\": \"daac\"}, \"unused\": {\"method\": \"daac\"}}",
       "variants.unused: is not listed in `methods`"},
  };
  for (const auto& [variants, says] : bad) {
    std::string j = json;
    const size_t at =
        j.find("{\"daac_dropout\": {\"method\": \"daac\", \"actor\": {\"dropout\": 0.3}}}");
    ASSERT_NE(at, std::string::npos);
    j.replace(
        at,
        std::string("{\"daac_dropout\": {\"method\": \"daac\", \"actor\": {\"dropout\": 0.3}}}")
            .size(),
        variants);
    itorl::core::write_file_atomic(file, j);
    const auto e = run_itorl("suite " + file + " --list --out " + dir.file("out2"));
    EXPECT_EQ(e.code, 1) << variants << "\n" << e.out;
    EXPECT_NE(e.out.find(says), std::string::npos) << variants << "\n" << e.out;
  }
}

TEST(Suite, ASweepRunsEveryMethodAtEveryValueAsARowOfItsOwn) {
  TempDir dir;
  nlohmann::json study = nlohmann::json::parse(suite_json(dir.file("out")));
  study["methods"] = {"daac", "small"};
  study["method_config"].erase("trans_bc");
  study["variants"] = {{"small", {{"method", "daac"}, {"actor", {{"embed", 8}}}}}};
  study["sweep"] = {{"suite.maps", {1, 2}}, {"actor.dropout+critic.dropout", {0, 0.2}}};
  const std::string json = study.dump(2);
  const std::string file = dir.file("s.json");
  itorl::core::write_file_atomic(file, json);
  const itorl::tools::Study s = itorl::tools::read_study(file);
  // Methods × the product of the values, the last key (in the file's key order) fastest.
  const std::vector<std::string> rows = {"daac@actor.dropout+critic.dropout=0,suite.maps=1",
                                         "daac@actor.dropout+critic.dropout=0,suite.maps=2",
                                         "daac@actor.dropout+critic.dropout=0.2,suite.maps=1",
                                         "daac@actor.dropout+critic.dropout=0.2,suite.maps=2",
                                         "small@actor.dropout+critic.dropout=0,suite.maps=1",
                                         "small@actor.dropout+critic.dropout=0,suite.maps=2",
                                         "small@actor.dropout+critic.dropout=0.2,suite.maps=1",
                                         "small@actor.dropout+critic.dropout=0.2,suite.maps=2"};
  EXPECT_EQ(s.methods, rows);
  const auto runs = itorl::tools::expand(s, file);
  ASSERT_EQ(runs.size(), rows.size() * 2);  // two seeds
  for (const auto& r : runs) {
    const auto& point = s.swept.at(r.method);
    EXPECT_EQ(r.config["method"], "daac") << r.method;
    EXPECT_EQ(r.config["suite"]["maps"], point.values[1]) << r.method;
    EXPECT_EQ(r.config["suite"]["preset"], "tiny") << r.method;  // the study's config stays
    EXPECT_EQ(r.config["actor"]["dropout"], point.values[0]) << r.method;
    EXPECT_EQ(r.config["critic"]["dropout"], point.values[0]) << r.method;
    // The variant's own overrides and its method's method_config reach its swept rows.
    EXPECT_EQ(r.config["actor"]["embed"], point.from == "small" ? 8 : 16) << r.method;
    EXPECT_EQ(r.config["critic"]["embed"], 16) << r.method;
    EXPECT_NE(r.dir.find("/" + r.method + "/seed"), std::string::npos) << r.dir;
  }

  const std::pair<std::string, std::string> bad[] = {
      {"{\"seed\": [1, 2]}", "sweep.seed: 'seed' is set by the study"},
      {"{\"suite.name\": [\"maze/multi/obs/coord\"]}", "sweep.suite.name: 'suite.name' is set"},
      {"{\"suite.maps\": []}", "sweep.suite.maps: expected a non-empty list"},
      {"{\"suite.maps\": [1, 1]}", "sweep.suite.maps: lists 1 twice"},
      {"{\"suite..maps\": [1]}", "is not a config key"},
      {"{\"actor.embed\": [{\"a\": 1}]}", "expected numbers, strings or booleans"},
      {"[1]", "sweep: expected an object"},
  };
  for (const auto& [sweep, says] : bad) {
    nlohmann::json j = study;
    j["sweep"] = nlohmann::json::parse(sweep);
    itorl::core::write_file_atomic(file, j.dump(2));
    const auto e = run_itorl("suite " + file + " --list --out " + dir.file("out2"));
    EXPECT_EQ(e.code, 1) << sweep << "\n" << e.out;
    EXPECT_NE(e.out.find(says), std::string::npos) << sweep << "\n" << e.out;
  }
}

TEST(Suite, ASweepOfOneNumericKeyTabulatesItsRowsAndPlotsSuccessAgainstTheValue) {
  TempDir dir;
  nlohmann::json study = nlohmann::json::parse(suite_json(dir.file("out")));
  study["methods"] = {"trans_bc"};
  study["seeds"] = {1};
  study["method_config"].erase("daac");
  study["sweep"] = {{"bc.lr", {0.0001, 0.001}}};
  const std::string json = study.dump(2);
  const std::string file = dir.file("s.json");
  itorl::core::write_file_atomic(file, json);
  const auto r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream table(dir.file("out/table.md"));
  const std::string md((std::istreambuf_iterator<char>(table)), std::istreambuf_iterator<char>());
  EXPECT_NE(md.find("| trans_bc@bc.lr=0.0001 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| trans_bc@bc.lr=0.001 |"), std::string::npos) << md;
  // One seed each: the cells say so rather than show a spread of 0.
  EXPECT_NE(md.find("(n = 1)"), std::string::npos) << md;
  EXPECT_EQ(md.find("± 0.00"), std::string::npos) << md;
  std::ifstream config(
      dir.file("out/maze_single_noobs_coord/trans_bc@bc.lr=0.001/seed1/config.json"));
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(config)["bc"]["lr"].get<double>(), 0.001);
  EXPECT_GT(fs::file_size(dir.file("out/plots/maze_single_noobs_coord_sweep.png")), 1000u);
  // Rows of one size: no plot against the parameter count.
  EXPECT_FALSE(fs::exists(dir.file("out/plots/maze_single_noobs_coord_sweep_parameters.png")));
}

// The sweep plot's bars: over seeds when there are several, else the one evaluation's binomial
// error (final.json's success_se), so a one-seed scaling curve (scaling_demos) still shows how far
// each point can move.
TEST(Suite, TheSweepPlotsErrorBarIsTheStandardErrorOverSeedsOrOfTheOneEvaluation) {
  using itorl::tools::mean_and_standard_error;
  auto [mean, se] = mean_and_standard_error({0.5}, {0.05});
  EXPECT_DOUBLE_EQ(mean, 0.5);
  EXPECT_DOUBLE_EQ(se, 0.05);  // the evaluation's own, as final.json has it
  std::tie(mean, se) = mean_and_standard_error({0.4, 0.6}, {0.049, 0.049});
  EXPECT_DOUBLE_EQ(mean, 0.5);
  EXPECT_NEAR(se, 0.1, 1e-12);  // sample std 0.1414 over sqrt(2), not the evaluations' 0.049
  std::tie(mean, se) = mean_and_standard_error({1.0}, {0.0});
  EXPECT_DOUBLE_EQ(se, 0.0);  // every episode succeeded: no bar
  std::tie(mean, se) = mean_and_standard_error({0.3}, {NAN});
  EXPECT_DOUBLE_EQ(mean, 0.3);
  EXPECT_TRUE(std::isnan(se)) << "no success_se: no bar, not a made-up one";
  EXPECT_THROW(mean_and_standard_error({}, {}), itorl::core::Error);
  EXPECT_THROW(mean_and_standard_error({0.5, 0.5}, {0.05}), itorl::core::Error);
}

TEST(Suite, ASweepOfANetworkWidthRecordsParameterCountsAndPlotsSuccessAgainstThem) {
  TempDir dir;
  nlohmann::json study = nlohmann::json::parse(suite_json(dir.file("out")));
  study["methods"] = {"trans_bc"};
  study["seeds"] = {1};
  study["method_config"].erase("daac");
  study["sweep"] = {{"actor.embed", {16, 32}}};
  const std::string file = dir.file("s.json");
  itorl::core::write_file_atomic(file, study.dump(2));
  const auto r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  std::vector<int64_t> totals;
  for (const char* row : {"trans_bc@actor.embed=16", "trans_bc@actor.embed=32"}) {
    std::ifstream in(
        dir.file(std::string("out/maze_single_noobs_coord/") + row + "/seed1/final.json"));
    const nlohmann::json p = nlohmann::json::parse(in).at("parameters");
    EXPECT_GT(p.at("actor").get<int64_t>(), 1000) << row;
    EXPECT_EQ(p.at("critic").get<int64_t>(), 0) << row;  // BC: no critic
    EXPECT_EQ(p.at("total").get<int64_t>(), p.at("actor").get<int64_t>()) << row;
    totals.push_back(p.at("total").get<int64_t>());
  }
  EXPECT_GT(totals[1], 2 * totals[0]) << "twice the width, more than twice the parameters";
  EXPECT_GT(fs::file_size(dir.file("out/plots/maze_single_noobs_coord_sweep_parameters.png")),
            1000u);
}

// Two suites in one output folder would restart or resume runs the other is training.
TEST(Suite, ASecondSuiteOnTheSameFolderIsRefusedWhileTheFirstHoldsIt) {
  TempDir dir;
  const std::string out = dir.file("out"), file = dir.file("s.json");
  itorl::core::write_file_atomic(file, suite_json(out));
  fs::create_directories(out);
  const int fd = open((out + "/.suite.lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);  // as a running suite holds it
  auto r = run_itorl("suite " + file);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("another `itorl study` is working in this folder"), std::string::npos)
      << r.out;
  EXPECT_FALSE(fs::exists(out + "/maze_single_noobs_coord"));
  r = run_itorl("suite " + file + " --table");
  EXPECT_EQ(r.code, 1) << r.out;
  r = run_itorl("suite " + file + " --list");  // looking is fine, with a note
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("note: another `itorl study` is working in"), std::string::npos) << r.out;
  close(fd);
  r = run_itorl("study " + file + " --list");  // the new name: no note of either kind
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("note:"), std::string::npos) << r.out;
}

// A SIGTERM to the suite reaches its runs mid-training: each checkpoints, the suite says it was
// interrupted; the same command resumes them (real resumption: the time budget counts all
// sittings) and finishes.
TEST(Suite, SigtermStopsRunsWithACheckpointAndTheNextCallResumesThem) {
  TempDir dir;
  const std::string out = dir.file("out"), file = dir.file("s.json");
  const std::string log_file = dir.file("log");
  const pid_t pid = start_long_suite(out, file, log_file);
  ASSERT_GE(pid, 0);
  struct StopOnFailure {  // a failed ASSERT below must not leave the suite training
    pid_t pid;
    bool reaped = false;
    ~StopOnFailure() {
      if (reaped) return;
      kill(pid, SIGTERM);
      waitpid(pid, nullptr, 0);
    }
  } guard{pid};
  const std::string metrics = out + "/maze_single_noobs_coord/daac/seed1/metrics.csv";
  for (int i = 0; i < 600 && !fs::exists(metrics); ++i) usleep(100000);
  ASSERT_TRUE(fs::exists(metrics));
  kill(pid, SIGTERM);
  int status = 0;
  pid_t waited = 0;
  for (int i = 0; i < 600 && (waited = waitpid(pid, &status, WNOHANG)) == 0; ++i) usleep(100000);
  ASSERT_EQ(waited, pid) << "the suite did not stop within 60 s";
  guard.reaped = true;
  // Interrupted is not success: 128 + SIGTERM, as a shell reports it.
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 128 + SIGTERM) << status;
  const std::string log = itorl::core::read_file(log_file);
  EXPECT_NE(log.find("interrupted"), std::string::npos) << log;
  EXPECT_NE(log.find("stopped"), std::string::npos) << log;
  EXPECT_EQ(log.find("FAILED"), std::string::npos) << log;
  const std::string seed1 = out + "/maze_single_noobs_coord/daac/seed1";
  EXPECT_TRUE(fs::exists(seed1 + "/checkpoints/latest.pt"));
  EXPECT_FALSE(fs::exists(seed1 + "/final.json"));
  const auto r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("resume daac maze/single/noobs/coord seed 1"), std::string::npos) << r.out;
  // With a time budget, what the run has trained of it (all its sittings count).
  {
    const size_t at = r.out.find("resume daac maze/single/noobs/coord seed 1");
    ASSERT_NE(at, std::string::npos) << r.out;
    const std::string line = r.out.substr(at, r.out.find('\n', at) - at);
    EXPECT_NE(line.find(" (logged "), std::string::npos) << line;
    EXPECT_NE(line.find(" of 100000000 env steps, "), std::string::npos) << line;
    EXPECT_NE(line.find(" of 0.3 min) (log: "), std::string::npos) << line;
  }
  EXPECT_TRUE(fs::exists(seed1 + "/final.json"));
  EXPECT_NE(itorl::core::read_file(seed1 + "/train.log").find("resumed at"), std::string::npos);
}

TEST(Suite, ASigkilledSuitesRunsStopWithACheckpointInsteadOfTrainingOnAsOrphans) {
  TempDir dir;
  const std::string out = dir.file("out"), file = dir.file("s.json");
  const pid_t pid = start_long_suite(out, file, dir.file("log"));
  ASSERT_GE(pid, 0);
  const std::string run = out + "/maze_single_noobs_coord/daac/seed1";
  for (int i = 0; i < 600 && !fs::exists(run + "/metrics.csv"); ++i) usleep(100000);
  ASSERT_TRUE(fs::exists(run + "/metrics.csv"));
  ASSERT_TRUE(itorl::core::FileLock::held_by_other(run + "/.train.lock"));  // it trains
  kill(pid, SIGKILL);  // no handler runs: only the kernel's parent-death signal reaches the runs
  waitpid(pid, nullptr, 0);
  bool stopped = false;
  for (int i = 0; i < 600 && !stopped; ++i) {
    stopped = !itorl::core::FileLock::held_by_other(run + "/.train.lock");
    if (!stopped) usleep(100000);
  }
  EXPECT_TRUE(stopped) << "the run still trains 60 s after its suite was killed";
  // The lock goes before the process has exited and flushed its output: give it a moment.
  std::string log;
  for (int i = 0; i < 100 && log.find("checkpoint written") == std::string::npos; ++i) {
    if (i > 0) usleep(100000);
    log = itorl::core::read_file(run + "/train.log");
  }
  EXPECT_NE(log.find("checkpoint written"), std::string::npos) << log;
  // The next suite resumes it (and finishes the study: each run's budget is 0.3 minutes).
  const auto r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("resume daac maze/single/noobs/coord seed 1"), std::string::npos) << r.out;
}

namespace {
// itorl run from the working folder `dir` (a bare suite name is looked up under it).
itorl::testing::Run run_itorl_in(const std::string& dir, const std::string& args) {
  itorl::testing::Run run;
  const std::string command = "cd '" + dir + "' && " + ITORL_EXE + " " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return {-1, "popen failed"};
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof buffer, pipe)) > 0) run.out.append(buffer, n);
  const int status = pclose(pipe);
  run.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}
}  // namespace

// `itorl study` (and its old name `itorl suite`, which says the new one) finds a bare name in
// benchmarks/studies/, then in the old benchmarks/suites/, then in the source tree.
TEST(Suite, ABareNameIsLookedUpInBenchmarksStudiesOrSuitesAndAMissingOneListsWhatIsThere) {
  TempDir dir;
  fs::create_directories(dir.file("benchmarks/suites"));
  itorl::core::write_file_atomic(dir.file("benchmarks/suites/mine.json"),
                                 suite_json(dir.file("out")));
  auto r = run_itorl_in(dir.path(), "suite mine --list");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("new       "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("`itorl suite` is now `itorl study`"), std::string::npos) << r.out;
  fs::create_directories(dir.file("benchmarks/studies"));
  itorl::core::write_file_atomic(dir.file("benchmarks/studies/theirs.json"),
                                 suite_json(dir.file("out2")));
  r = run_itorl_in(dir.path(), "study theirs --list");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("study t: "), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("is now"), std::string::npos) << r.out;
  r = run_itorl_in(dir.path(), "study mine --list");  // the old folder still works
  ASSERT_EQ(r.code, 0) << r.out;
  r = run_itorl_in(dir.path(), "suite mien --list");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("benchmarks/suites/mien.json"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("the study files known:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" mine"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" dn_small"), std::string::npos) << r.out;  // the source tree's too
}

// From a folder with no benchmarks/studies (or suites) of its own, a bare name is the source tree's
// study file (its runs go under the working folder, or --out).
TEST(Suite, ABareNameIsFoundInTheSourceTreeFromAnyFolder) {
  TempDir dir;
  const auto r = run_itorl_in(dir.path(), "study dn_small --list --out " + dir.file("out"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("study dn_small"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir.file("out")));  // --list writes nothing
}

// The study files shipped in benchmarks/studies/ are what users run for hours: every run's
// config must load and its networks build (--list does both and writes nothing; the scratch
// --out keeps the source tree's results out of it), and the suite says how many runs it has.
TEST(Suite, EveryShippedSuiteFileLoadsEveryRunsConfig) {
  TempDir dir;
  int files = 0;
  for (const auto& entry :
       fs::directory_iterator(std::string(ITORL_SOURCE_DIR) + "/benchmarks/studies")) {
    if (entry.path().extension() != ".json") continue;
    ++files;
    const std::string name = entry.path().stem().string();
    std::ifstream in(entry.path());
    const nlohmann::json s = nlohmann::json::parse(in);
    size_t runs = s["methods"].size() * s["tasks"].size() * s["seeds"].size();
    if (s.contains("sweep"))
      for (const auto& [key, values] : s["sweep"].items()) runs *= values.size();
    const auto r = run_itorl("study " + entry.path().string() + " --list --out " + dir.file(name));
    ASSERT_EQ(r.code, 0) << name << ":\n" << r.out;
    EXPECT_EQ(count(r.out, "new       "), static_cast<int>(runs)) << name << ":\n" << r.out;
    EXPECT_NE(r.out.find(std::to_string(runs) + " runs ("), std::string::npos) << r.out;
  }
  EXPECT_GE(files, 7);  // dn_small, dn_small_60, dn_paper, manip_small, control_small, scaling_*
}

// A run of `ranks` 2 takes two of the --parallel slots: with parallel 2 the second run starts
// only when the first has finished.
TEST(Suite, ARunOfTwoRanksTakesTwoParallelSlots) {
  TempDir dir;
  const std::string out = dir.file("out"), file = dir.file("s.json");
  std::string json = suite_json(out);
  json.replace(json.find("\"threads\": 1,"), std::string("\"threads\": 1,").size(),
               "\"threads\": 1, \"ranks\": 2,");
  itorl::core::write_file_atomic(file, json);
  const auto r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  const size_t first_done = r.out.find("finished "), second_start = r.out.find("[2/4] start");
  ASSERT_NE(first_done, std::string::npos) << r.out;
  ASSERT_NE(second_start, std::string::npos) << r.out;
  EXPECT_LT(first_done, second_start) << r.out;
  for (const char* m : {"daac", "trans_bc"}) {
    const std::string run = out + "/maze_single_noobs_coord/" + m + "/seed1";
    EXPECT_TRUE(fs::exists(run + "/final.json"));
    const auto config = nlohmann::json::parse(itorl::core::read_file(run + "/config.json"));
    EXPECT_EQ(config.at("ranks").get<int>(), 2);
  }
}

// Runs finished on machines of different speed reach different env steps in the same minutes:
// the second table compares them at the env steps all of a task's runs evaluated at.
TEST(Suite, TheTableAtEqualEnvStepsTakesEveryRunAtTheStepsAllOfThemEvaluatedAt) {
  TempDir dir;
  const std::string out = dir.file("out"), file = dir.file("s.json");
  std::string json = suite_json(out);
  json.replace(json.find("\"methods\": [\"daac\", \"trans_bc\"]"), 31,
               "\"methods\": [\"daac\", \"trans_bc\", \"track\"]");
  itorl::core::write_file_atomic(file, json);
  // Six finished runs, made by hand: final.json and, but for track's (it does not train),
  // metrics.csv (env steps, seen success).
  const auto make_run = [&](const std::string& method, int seed,
                            const std::vector<std::pair<int, double>>& rows) {
    const std::string run =
        out + "/maze_single_noobs_coord/" + method + "/seed" + std::to_string(seed);
    fs::create_directories(run);
    std::string csv = "env_steps,elapsed_s,updates,success_seen,success_new_demo\n";
    for (const auto& [steps, seen] : rows)
      csv += std::to_string(steps) + "," + std::to_string(steps) + ",1," + std::to_string(seen) +
             ",0.5\n";
    if (method != "track") itorl::core::write_file_atomic(run + "/metrics.csv", csv);
    const nlohmann::json final_json = {
        {"env_steps", rows.back().first},
        {"seen", {{"success", rows.back().second}, {"episodes", 10}}},
        {"new_demo", {{"success", 0.5}, {"episodes", 10}}}};
    itorl::core::write_file_atomic(run + "/final.json", final_json.dump());
  };
  make_run("track", 1, {{0, 0.9}});
  make_run("track", 2, {{0, 0.7}});
  make_run("daac", 1, {{80, 0.1}, {160, 0.2}, {240, 0.3}, {250, 0.4}});
  make_run("daac", 2, {{80, 0.2}, {160, 0.4}, {205, 0.6}});
  make_run("trans_bc", 1, {{80, 0.5}, {160, 0.6}});
  make_run("trans_bc", 2, {{80, 0.7}, {160, 0.8}, {240, 0.9}});
  auto r = run_itorl("suite " + file);  // nothing to run: it writes the tables
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(count(r.out, "] start"), 0) << r.out;
  // 160 is the largest step all four evaluated at; the final table has the last rows instead.
  std::string md = itorl::core::read_file(out + "/table.md"),
              csv = itorl::core::read_file(out + "/table_steps.csv");
  EXPECT_NE(md.find("| daac | 0.50 ± 0.10 | 0.50 ± 0.00 |"), std::string::npos) << md;
  EXPECT_NE(md.find("## At equal env steps"), std::string::npos) << md;
  EXPECT_NE(md.find("single/noobs/coord seen at 160 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| daac | 0.30 ± 0.10 | 0.50 ± 0.00 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| trans_bc | 0.70 ± 0.10 | 0.50 ± 0.00 |"), std::string::npos) << md;
  EXPECT_EQ(csv,
            "task,method,split,env_steps,exact,mean,std,seeds\n"
            "maze/single/noobs/coord,daac,seen,160,1,0.3000,0.1414,2\n"
            "maze/single/noobs/coord,daac,new_demo,160,1,0.5000,0.0000,2\n"
            "maze/single/noobs/coord,trans_bc,seen,160,1,0.7000,0.1414,2\n"
            "maze/single/noobs/coord,trans_bc,new_demo,160,1,0.5000,0.0000,2\n"
            "maze/single/noobs/coord,track,seen,160,1,0.8000,0.1414,2\n"
            "maze/single/noobs/coord,track,new_demo,160,1,0.5000,0.0000,2\n");
  EXPECT_EQ(count(md, "|---|---|---|\n"), 2) << md;  // both tables: method and two splits
  // The curves against minutes and against env steps.
  EXPECT_TRUE(fs::exists(out + "/plots/maze_single_noobs_coord.png"));
  EXPECT_TRUE(fs::exists(out + "/plots/maze_single_noobs_coord_steps.png"));
  // A run's final evaluation after the common step counts (trans_bc seed 1 now ends at 200,
  // evaluated twice there, as a run resumed after its end is): the others stay at 160, one
  // evaluation interval before it.
  make_run("trans_bc", 1, {{80, 0.5}, {160, 0.6}, {200, 0.65}, {200, 0.65}});
  r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(itorl::core::read_file(out + "/table_steps.csv")
                .find("maze/single/noobs/coord,trans_bc,seen,160,1,0.7000,0.1414,2\n"),
            std::string::npos);

  // No step in common (another evaluation cadence): each run at its last evaluation at or
  // before the fewest env steps any of them reached (200, trans_bc seed 1's last).
  make_run("trans_bc", 1, {{100, 0.5}, {200, 0.6}});
  r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  md = itorl::core::read_file(out + "/table.md");
  csv = itorl::core::read_file(out + "/table_steps.csv");
  EXPECT_NE(md.find("single/noobs/coord seen at most 200 |"), std::string::npos) << md;
  EXPECT_NE(csv.find("maze/single/noobs/coord,daac,seen,200,0,0.3000,0.1414,2\n"),
            std::string::npos)
      << csv;
  EXPECT_NE(csv.find("maze/single/noobs/coord,trans_bc,seen,200,0,0.7000,0.1414,2\n"),
            std::string::npos)
      << csv;

  // Cadences that meet only far before the end (every 40 and every 60 env steps: at 120) are
  // compared near the end instead, at most at the fewest env steps reached (200).
  make_run("daac", 1, {{40, 0.1}, {80, 0.1}, {120, 0.1}, {160, 0.1}, {200, 0.3}});
  make_run("daac", 2, {{60, 0.2}, {120, 0.2}, {180, 0.5}, {240, 0.6}});
  make_run("trans_bc", 1, {{120, 0.6}, {240, 0.7}});
  make_run("trans_bc", 2, {{120, 0.8}, {240, 0.9}});
  r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  csv = itorl::core::read_file(out + "/table_steps.csv");
  EXPECT_NE(csv.find("maze/single/noobs/coord,daac,seen,200,0,0.4000,0.1414,2\n"),
            std::string::npos)
      << csv;
  EXPECT_NE(csv.find("maze/single/noobs/coord,trans_bc,seen,200,0,0.7000,0.1414,2\n"),
            std::string::npos)
      << csv;
  // A run with no evaluation by then (trans_bc seed 2's first now at 240) is left out of its
  // cells, and the cell says how many seeds it has.
  make_run("trans_bc", 2, {{240, 0.9}});
  r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  md = itorl::core::read_file(out + "/table.md");
  EXPECT_NE(md.find("| trans_bc | 0.80 ± 0.10 | 0.50 ± 0.00 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| trans_bc | 0.60 (n = 1) (1/2) | 0.50 (n = 1) (1/2) |"), std::string::npos)
      << md;
  // track, which does not train, is at its final evaluation whatever the step; a trained run
  // without a metrics.csv is left out.
  fs::remove(out + "/maze_single_noobs_coord/trans_bc/seed1/metrics.csv");
  r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  csv = itorl::core::read_file(out + "/table_steps.csv");
  EXPECT_EQ(csv.find("maze/single/noobs/coord,trans_bc,seen"), std::string::npos) << csv;
  EXPECT_NE(csv.find("maze/single/noobs/coord,track,seen,200,0,0.8000,0.1414,2\n"),
            std::string::npos)
      << csv;
}

TEST(Suite, OnlyTheSelectedRunsStartAndMaxRunsStopsAfterThatMany) {
  TempDir dir;
  const std::string out = dir.file("out"), file = dir.file("s.json");
  itorl::core::write_file_atomic(file, suite_json(out));
  const std::string task = out + "/maze_single_noobs_coord/";
  // A name the study does not have is refused before anything is made, naming the option,
  // the value and what the study has.
  for (const char* value : {"--methods daac,nope", "--tasks maze/multi/noobs/coord", "--seeds 3",
                            "--seeds x", "--max-runs 0"}) {
    const std::string bad = value;
    const auto r = run_itorl("suite " + file + " " + bad);
    EXPECT_NE(r.code, 0) << bad << "\n" << r.out;
    const std::string option = bad.substr(0, bad.find(' '));
    EXPECT_NE(r.out.find(option), std::string::npos) << bad << "\n" << r.out;
    EXPECT_FALSE(fs::exists(out)) << bad;
  }
  {
    const auto r = run_itorl("suite " + file + " --methods nope");
    EXPECT_NE(r.out.find("daac, trans_bc"), std::string::npos) << r.out;
  }
  // --list with a selection lists only the selected runs.
  {
    const auto r = run_itorl("suite " + file + " --list --methods trans_bc");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_EQ(count(r.out, "new "), 2) << r.out;
    EXPECT_EQ(r.out.find("/daac/"), std::string::npos) << r.out;
  }
  // Only trans_bc seed 2 runs; the others are not touched.
  {
    const auto r = run_itorl("suite " + file + " --methods trans_bc --seeds 2");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_EQ(count(r.out, "] start"), 1) << r.out;
    EXPECT_EQ(count(r.out, "finished trans_bc"), 1) << r.out;
    EXPECT_TRUE(fs::exists(task + "trans_bc/seed2/final.json"));
    EXPECT_FALSE(fs::exists(task + "trans_bc/seed1"));
    EXPECT_FALSE(fs::exists(task + "daac"));
  }
  // --max-runs 1 starts one of the two daac runs and says how many of the selected remain; the
  // table and the count of finished runs are still the whole study's.
  {
    const auto r = run_itorl("suite " + file + " --methods daac --max-runs 1");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_EQ(count(r.out, "] start"), 1) << r.out;
    EXPECT_NE(r.out.find("[1/1] start daac maze/single/noobs/coord seed 1"), std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("--max-runs 1: 1 started, 1 left"), std::string::npos) << r.out;
    const std::string table = itorl::core::read_file(out + "/table.md");
    EXPECT_NE(table.find("| daac |"), std::string::npos) << table;
    EXPECT_NE(table.find("| trans_bc |"), std::string::npos) << table;
    EXPECT_TRUE(fs::exists(task + "daac/seed1/final.json"));
    EXPECT_FALSE(fs::exists(task + "daac/seed2"));
    EXPECT_FALSE(fs::exists(task + "trans_bc/seed1"));
    EXPECT_NE(r.out.find("(2 of 4 runs finished)"), std::string::npos) << r.out;
  }
}

TEST(Suite, SeedTableGivesOneTasksRowsOverSeedsWithTheLargerOfTheTwoErrors) {
  TempDir dir;
  const std::string runs = dir.file("runs.csv");
  itorl::core::write_file_atomic(
      runs,
      "task,method,seed,env_steps,updates,minutes,seen,new_demo,new_map,seen_episodes,"
      "new_demo_episodes,new_map_episodes\n"
      "a,daac,1,0,,,0.2000,0.5000,0.5000,100,100,100\n"
      "a,daac,2,0,,,0.4000,0.5000,0.5000,100,100,100\n"
      "b,daac,1,0,,,1.0000,1.0000,1.0000,100,100,100\n");
  const auto table = [&](const std::string& options) {
    const std::string awk = "awk " + options + " -f " + std::string(ITORL_SOURCE_DIR) +
                            "/benchmarks/seed_table.awk " + runs;
    FILE* pipe = popen(awk.c_str(), "r");
    std::string out;
    for (char buffer[512]; pipe && std::fgets(buffer, sizeof buffer, pipe);) out += buffer;
    EXPECT_EQ(pipe ? pclose(pipe) : -1, 0) << out;
    return out;
  };
  // Task a alone: seen 0.3, its seeds' spread (std 0.141 / sqrt 2 = 0.100) above the pooled
  // binomial error (sqrt(0.3 · 0.7 / 200) = 0.032); new_demo the binomial one (spread 0).
  const std::string a = table("-v task=a");
  EXPECT_NE(a.find("| daac | 2 | 0.300 ± 0.100 (s 0.100, b 0.032) | 0.500 ± 0.035 (s 0.000, "
                   "b 0.035) |"),
            std::string::npos)
      << a;
  // Without task, the method's three runs on both tasks pool into one row.
  EXPECT_NE(table("").find("| daac | 3 |"), std::string::npos);
}

// The study's curves show the floor: a method that does not train (track) is drawn as a level
// line at its mean final success over seeds, across the trained methods' curves.
TEST(Suite, TheCurvesDrawTheUntrainedFloorAsALevelLineAcrossTheTrainedOnes) {
  TempDir dir;
  std::vector<itorl::tools::StudyRun> runs;
  const auto add = [&](const std::string& method, const std::string& base, uint64_t seed,
                       double success, bool metrics) {
    itorl::tools::StudyRun r;
    r.method = method;
    r.task = "maze/single/noobs/coord";
    r.seed = seed;
    r.dir = dir.file(method + std::to_string(seed));
    r.resolved = {{"method", base}};
    fs::create_directories(r.dir);
    itorl::core::write_file_atomic(r.dir + "/final.json",
                                   nlohmann::json{{"seen", {{"success", success}}}}.dump());
    if (metrics)
      itorl::core::write_file_atomic(r.dir + "/metrics.csv",
                                     "env_steps,elapsed_s,success_seen\n10000,60,0.2\n20000,120," +
                                         std::to_string(success) + "\n");
    runs.push_back(r);
  };
  add("daac", "daac", 1, 0.6, true);
  add("track", "track", 1, 0.3, false);
  add("track", "track", 2, 0.5, false);
  size_t drawn = 0;
  const itorl::core::LinePlot plot =
      itorl::tools::task_curves("maze/single/noobs/coord", "seen", {"daac", "track"}, runs, &drawn,
                                itorl::tools::CurveX::kEnvSteps);
  EXPECT_EQ(drawn, 1u);  // the trained curve
  const auto labels = plot.labels();
  ASSERT_EQ(labels.size(), 2u);
  EXPECT_EQ(labels[1], "track (no training)");
  const auto floor = plot.values("track (no training)");
  ASSERT_EQ(floor.size(), 2u);
  EXPECT_NEAR(floor[0], 0.4, 1e-12);  // the mean of its two seeds
  EXPECT_NEAR(floor[1], 0.4, 1e-12);
  EXPECT_EQ(plot.xs("track (no training)"), (std::vector<double>{10, 20}));  // daac's span
}
