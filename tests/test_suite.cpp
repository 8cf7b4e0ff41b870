// itorl suite: runs methods × tasks × seeds, skips finished runs, resumes interrupted ones, and
// writes the table and the curves.

#include <gtest/gtest.h>

#include <filesystem>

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
  EXPECT_TRUE(fs::exists(out + "/plots/maze_single_noobs_coord.png"));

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
}
