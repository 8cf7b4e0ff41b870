// itorl suite: runs methods × tasks × seeds, skips finished runs, resumes interrupted ones, and
// writes the table and the curves.

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "tests/test_support.h"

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
  EXPECT_TRUE(fs::exists(out + "/plots/maze_single_noobs_coord.png"));
  // runs.csv: one row per finished run, its final evaluation beside its budget.
  const std::string runs = itorl::core::read_file(out + "/runs.csv");
  EXPECT_EQ(count(runs, "\n"), 1 + 4) << runs;
  const size_t row = runs.find("maze/single/noobs/coord,daac,2,");
  ASSERT_NE(row, std::string::npos) << runs;
  char seen[32];
  std::snprintf(seen, sizeof seen, ",%.4f,", v[1]);
  EXPECT_NE(runs.substr(row, runs.find('\n', row) - row).find(seen), std::string::npos) << runs;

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
  r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("3 finished, 1 to run"), std::string::npos) << r.out;
  EXPECT_EQ(count(r.out, "resume daac"), 1) << r.out;
  EXPECT_TRUE(fs::exists(seed1 + "/final.json"));
}

TEST(Suite, BadSuiteFileIsRefusedBeforeAnyRunStarts) {
  TempDir dir;
  const std::string file = dir.file("s.json");
  std::string bad = suite_json(dir.file("out"));
  bad.replace(bad.find("\"trans_bc\"]"), 11, "\"trans_cb\"]");
  itorl::core::write_file_atomic(file, bad);
  auto r = run_itorl("suite " + file);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("s.json"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("unknown method 'trans_cb'"), std::string::npos) << r.out;
  // A config key that does not exist fails for every run before the first starts.
  bad = suite_json(dir.file("out"));
  bad.replace(bad.find("\"threads\""), 9, "\"thread\"");
  itorl::core::write_file_atomic(file, bad);
  r = run_itorl("suite " + file);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("threads"), std::string::npos) << r.out;  // the nearest key
  EXPECT_FALSE(fs::exists(dir.file("out/maze_single_noobs_coord")));
  // The same seed twice would make two runs share one folder.
  bad = suite_json(dir.file("out"));
  bad.replace(bad.find("[1, 2]"), 6, "[1, 1]");
  itorl::core::write_file_atomic(file, bad);
  r = run_itorl("suite " + file);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("seeds: lists the same entry twice"), std::string::npos) << r.out;
}

// A SIGTERM to the suite reaches its runs mid-training: each checkpoints, the suite says it was
// interrupted; the same command resumes them (real resumption: the time budget counts all
// sittings) and finishes.
TEST(Suite, SigtermStopsRunsWithACheckpointAndTheNextCallResumesThem) {
  TempDir dir;
  const std::string out = dir.file("out"), file = dir.file("s.json");
  std::string json = suite_json(out);
  json.replace(json.find("\"env_steps\": 120"), 16,
               "\"env_steps\": 100000000, \"max_minutes\": 0.3");
  itorl::core::write_file_atomic(file, json);
  const std::string cmd =
      std::string(ITORL_EXE) + " suite " + file + " > " + dir.file("log") + " 2>&1 & echo $!";
  FILE* p = popen(cmd.c_str(), "r");
  int pid = 0;
  ASSERT_EQ(fscanf(p, "%d", &pid), 1);
  pclose(p);
  const std::string metrics = out + "/maze_single_noobs_coord/daac/seed1/metrics.csv";
  for (int i = 0; i < 600 && !fs::exists(metrics); ++i) usleep(100000);
  ASSERT_TRUE(fs::exists(metrics));
  kill(pid, SIGTERM);
  for (int i = 0; i < 600 && kill(pid, 0) == 0; ++i) usleep(100000);
  const std::string log = itorl::core::read_file(dir.file("log"));
  EXPECT_NE(log.find("interrupted"), std::string::npos) << log;
  EXPECT_NE(log.find("stopped"), std::string::npos) << log;
  EXPECT_EQ(log.find("FAILED"), std::string::npos) << log;
  const std::string seed1 = out + "/maze_single_noobs_coord/daac/seed1";
  EXPECT_TRUE(fs::exists(seed1 + "/checkpoints/latest.pt"));
  EXPECT_FALSE(fs::exists(seed1 + "/final.json"));
  const auto r = run_itorl("suite " + file);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("resume daac maze/single/noobs/coord seed 1"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(seed1 + "/final.json"));
  EXPECT_NE(itorl::core::read_file(seed1 + "/train.log").find("resumed at"), std::string::npos);
}
