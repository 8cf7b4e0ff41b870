// Every file a run and the commands after it write, under a full disk: a tmpfs of a few hundred
// kilobytes in a mount namespace of the test's own (root and unshare; skipped with the reason
// otherwise), filled to where the next file does not fit. A write that fails must end the command
// with one line naming the file (exit code 1), and leave the files written before it whole and
// no temporary file behind.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "algos/checkpoint.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_text.h"
#include "core/metrics.h"
#include "tests/test_support.h"

namespace fs = std::filesystem;
using itorl::testing::TempDir;

namespace {

const std::string kTiny =
    " --set suite.preset=tiny --set threads=1 --set train.envs=4 --set train.warmup_steps=40"
    " --set train.eval_every=80 --set train.checkpoint_every=80 --set eval.episodes=2"
    " --set eval.envs=2 --set train.keep_best=new_demo --set train.tensorboard=true";

// What one command did on a small disk: its exit code and output, and what it left on the disk
// (copied out before the disk went).
struct Outcome {
  int code = -1;
  std::string out;
  std::string kept;  // the disk's files, copied here
};

// Runs `script` (sh; $DISK is the disk) in a mount namespace of its own where the disk is a
// tmpfs of `kb` kilobytes, filled first with `fill` (a shell command run once the disk is
// mounted: it may copy files in, then fill what is left but `free_pages` pages).
Outcome on_small_disk(const TempDir& dir, const std::string& name, int kb, const std::string& fill,
                      int free_pages, const std::string& script) {
  const std::string disk = dir.file(name + ".disk"), kept = dir.file(name + ".kept");
  fs::create_directories(disk);
  fs::create_directories(kept);
  std::ostringstream s;
  s << "set -u\nDISK=" << disk << "\n"
    << "mount -t tmpfs -o size=" << kb << "k itorl-disk \"$DISK\" || exit 97\n"
    << fill << "\n"
    << "cat /dev/zero > \"$DISK/.filler\" 2>/dev/null\n"
    << "truncate -s -" << free_pages * 4096 << " \"$DISK/.filler\"\n"
    << script << " > " << dir.file(name + ".out") << " 2>&1\n"
    << "code=$?\nrm -f \"$DISK/.filler\"\ncp -a \"$DISK/.\" " << kept << "/\nexit $code\n";
  const std::string file = dir.file(name + ".sh");
  itorl::core::write_file_atomic(file, s.str());
  const int status = std::system(("unshare -m sh " + file).c_str());
  Outcome o;
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (fs::exists(dir.file(name + ".out"))) o.out = itorl::core::read_file(dir.file(name + ".out"));
  o.kept = kept;
  return o;
}

// Why this machine cannot make a small disk ("" if it can).
std::string why_no_small_disk() {
  const TempDir dir;
  const Outcome o = on_small_disk(dir, "probe", 64, "", 0, "true");
  if (o.code == 0) return "";
  return "cannot mount a tmpfs in a mount namespace of its own (needs root and unshare): exit " +
         std::to_string(o.code);
}

// The file a one-line `itorl: error:` names (under `disk`), or "" when there is none.
std::string named_file(const std::string& out, const std::string& disk) {
  const std::string prefix = "itorl: error: " + disk + "/";
  const size_t at = out.find(prefix);
  if (at == std::string::npos) return "";
  const size_t begin = at + prefix.size();
  return out.substr(begin, out.find(':', begin) - begin);
}

// What must hold after any command on the disk, whether it finished or failed: no temporary
// file, every JSON file parses, every metrics row is whole, every checkpoint's checksum holds.
void expect_whole(const std::string& kept, const std::string& what) {
  for (const auto& e : fs::recursive_directory_iterator(kept)) {
    const std::string path = e.path().string(), file = e.path().filename().string();
    if (e.is_directory()) {
      EXPECT_EQ(file.find(".tmp"), std::string::npos) << what << ": a temporary folder " << path;
      continue;
    }
    EXPECT_EQ(file.find(".tmp"), std::string::npos) << what << ": a temporary file " << path;
    if (e.path().extension() == ".json") {
      EXPECT_NO_THROW((void)itorl::core::read_json_file(path)) << what << ": " << path;
    } else if (file == "metrics.csv") {
      EXPECT_NO_THROW((void)itorl::core::read_metrics_csv(path)) << what << ": " << path;
    } else if (e.path().extension() == ".pt" &&
               e.path().parent_path().filename() == "checkpoints") {
      EXPECT_NO_THROW((void)itorl::algos::read_checkpoint_payload(path)) << what << ": " << path;
    }
  }
}

}  // namespace

// A run resumed from its checkpoint at 80 env steps to 160, with the disk full at more and more
// of the way: each failure names the file that did not fit, and the run folder stays whole.
TEST(FullDisk, EveryFileOfARunIsAnErrorNamingItWhenTheDiskFills) {
  const std::string why = why_no_small_disk();
  if (!why.empty()) GTEST_SKIP() << why;
  TempDir dir;
  const std::string seed = dir.file("seed");
  const auto first =
      itorl::testing::run_itorl("train --run " + seed + kTiny + " --set train.env_steps=80");
  ASSERT_EQ(first.code, 0) << first.out;
  const std::string resume =
      std::string(ITORL_EXE) + " train --resume --run \"$DISK/run\" --set train.env_steps=160";
  std::map<std::string, int> named;  // file → the free pages at which it was the one named
  bool finished = false;
  for (int pages = 0; pages <= 400 && !finished; pages += pages < 16 ? 1 : pages < 64 ? 8 : 40) {
    const std::string name = "free" + std::to_string(pages);
    const Outcome o =
        on_small_disk(dir, name, 4096, "cp -a " + seed + " \"$DISK/run\"", pages, resume);
    ASSERT_NE(o.code, 97) << "the disk could not be mounted";
    expect_whole(o.kept, name);
    if (o.code == 0) {
      finished = true;
      break;
    }
    EXPECT_EQ(o.code, 1) << name << ":\n" << o.out;
    const std::string file = named_file(o.out, dir.file(name + ".disk") + "/run");
    EXPECT_FALSE(file.empty()) << name << ": the error names no file of the run:\n" << o.out;
    EXPECT_NE(o.out.find("the disk is full"), std::string::npos) << name << ":\n" << o.out;
    if (!file.empty() && !named.count(file)) named[file] = pages;
    // The evaluation the seed run wrote is as it was.
    EXPECT_EQ(itorl::core::read_file(o.kept + "/run/eval/80.json"),
              itorl::core::read_file(seed + "/eval/80.json"))
        << name;
  }
  EXPECT_TRUE(finished) << "the run never finished: the disk was too small";
  // A new run, from no room up one page at a time: each file it creates in turn (config.json,
  // demos.h5, metrics.csv, the event stream, its first evaluation...) is the first that does not
  // fit, until its first checkpoint or best policy.
  for (int pages = 0; pages <= 200; ++pages) {
    const std::string name = "new" + std::to_string(pages);
    const Outcome o = on_small_disk(dir, name, 4096, "", pages,
                                    std::string(ITORL_EXE) + " train --run \"$DISK/run\"" + kTiny +
                                        " --set train.env_steps=80");
    ASSERT_NE(o.code, 97) << "the disk could not be mounted";
    expect_whole(o.kept, name);
    ASSERT_EQ(o.code, 1) << name << ":\n" << o.out;
    EXPECT_NE(o.out.find("the disk is full"), std::string::npos) << name << ":\n" << o.out;
    const std::string file = named_file(o.out, dir.file(name + ".disk") + "/run");
    EXPECT_FALSE(file.empty()) << name << ": the error names no file of the run:\n" << o.out;
    if (!file.empty() && !named.count(file)) named[file] = pages;
    if (file.rfind("checkpoints/", 0) == 0 || file.rfind("best.new/", 0) == 0) break;
  }
  std::string seen;
  for (const auto& [file, pages] : named) seen += " " + file + " (" + std::to_string(pages) + ")";
  RecordProperty("files_named", seen);
  std::printf("files named, with the free pages at which each first failed:%s\n", seen.c_str());
  for (const std::string must : {"config.json", "demos.h5", "metrics.csv", "eval/160.json",
                                 "best.new/policy.pt", "checkpoints/latest.pt"})
    EXPECT_TRUE(named.count(must)) << must << " never failed; named:" << seen;
  bool events = false;  // tb/events.out.tfevents.<time>.<host>
  for (const auto& [file, pages] : named) events = events || file.rfind("tb/events.out.", 0) == 0;
  EXPECT_TRUE(events) << "the event stream never failed; named:" << seen;
}

// A run killed between its final checkpoint and final.json, resumed on a full disk: final.json is
// the only file it writes (the evaluation is on record, nothing is trained), and the error names
// it; with room again the same resume finishes it.
TEST(FullDisk, AFinishedRunsFinalJsonIsAnErrorNamingItWhenTheDiskIsFull) {
  const std::string why = why_no_small_disk();
  if (!why.empty()) GTEST_SKIP() << why;
  TempDir dir;
  const std::string seed = dir.file("seed");
  const auto killed = itorl::testing::run_with_failpoints(
      "run.kill_before_final", "train --run " + seed + kTiny + " --set train.env_steps=80");
  ASSERT_NE(killed.code, 0) << killed.out;
  ASSERT_FALSE(fs::exists(seed + "/final.json")) << killed.out;
  const Outcome o = on_small_disk(dir, "final", 4096, "cp -a " + seed + " \"$DISK/run\"", 0,
                                  std::string(ITORL_EXE) + " train --resume --run \"$DISK/run\"");
  ASSERT_NE(o.code, 97) << "the disk could not be mounted";
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_EQ(named_file(o.out, dir.file("final.disk") + "/run"), "final.json") << o.out;
  EXPECT_NE(o.out.find("the disk is full"), std::string::npos) << o.out;
  expect_whole(o.kept, "final");
  EXPECT_FALSE(fs::exists(o.kept + "/run/final.json"));
  EXPECT_EQ(itorl::core::read_file(o.kept + "/run/metrics.csv"),
            itorl::core::read_file(seed + "/metrics.csv"));
  const auto r = itorl::testing::run_itorl("train --resume --run " + seed);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(itorl::core::read_json_file(seed + "/final.json").at("env_steps").get<int>(), 80);
}

// The commands that read a trained run and write beside it, on a disk with no room left: each is
// an error naming the file it could not write, and a file it replaces stays as it was.
TEST(FullDisk, EveryCommandAfterTrainingIsAnErrorNamingItsFileWhenTheDiskIsFull) {
  const std::string why = why_no_small_disk();
  if (!why.empty()) GTEST_SKIP() << why;
  TempDir dir;
  const std::string seed = dir.file("seed");
  auto r = itorl::testing::run_itorl("train --run " + seed + kTiny + " --set train.env_steps=80");
  ASSERT_EQ(r.code, 0) << r.out;
  // Files the commands below replace, written while there is room.
  r = itorl::testing::run_itorl("report --run " + seed + " --episodes 0");
  ASSERT_EQ(r.code, 0) << r.out;
  r = itorl::testing::run_itorl("plot --run " + seed);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string report = itorl::core::read_file(seed + "/report.html");
  struct Case {
    std::string name, args, file, scratch;
  } cases[] = {
      {"plot", "plot --run \"$DISK/run\"", "run/plots/", "run/plots/"},
      {"report", "report --run \"$DISK/run\" --episodes 0", "run/report.html", "run/.report.tmp"},
      {"export", "export --run \"$DISK/run\" --out \"$DISK/policy\"", "policy", "policy"},
      {"render", "render --run \"$DISK/run\" --split new_demo --grid 2 --out \"$DISK/grid.png\"",
       "grid.png", ".grid.tmp"},
      {"demos", "demos --suite maze/single/noobs/coord --preset tiny --out \"$DISK/d.h5\"", "d.h5",
       "d.h5"},
  };
  for (const auto& c : cases) {
    const Outcome o = on_small_disk(dir, c.name, 4096, "cp -a " + seed + " \"$DISK/run\"", 0,
                                    std::string(ITORL_EXE) + " " + c.args);
    ASSERT_NE(o.code, 97) << "the disk could not be mounted";
    EXPECT_EQ(o.code, 1) << c.name << ":\n" << o.out;
    // The file it could not write: the output, or one of the pictures a page or grid is made of
    // (in a scratch folder beside it, removed again).
    const std::string disk = dir.file(c.name + ".disk");
    const std::string named_path = named_file(o.out, disk);
    ASSERT_FALSE(named_path.empty()) << c.name << ":\n" << o.out;
    EXPECT_TRUE(named_path.rfind(c.file, 0) == 0 || named_path.rfind(c.scratch, 0) == 0)
        << c.name << ":\n"
        << o.out;
    EXPECT_NE(o.out.find("the disk is full"), std::string::npos) << c.name << ":\n" << o.out;
    expect_whole(o.kept, c.name);
    EXPECT_EQ(itorl::core::read_file(o.kept + "/run/report.html"), report) << c.name;
    EXPECT_FALSE(fs::exists(o.kept + "/d.h5")) << c.name;
    EXPECT_FALSE(fs::exists(o.kept + "/grid.png")) << c.name;
  }
}

// A study's tables rewritten on a full disk (`itorl study --table`): an error naming the table it
// could not write, the tables before it as they were, no temporary left.
TEST(FullDisk, AStudysTablesAreAnErrorNamingTheFileWhenTheDiskIsFull) {
  const std::string why = why_no_small_disk();
  if (!why.empty()) GTEST_SKIP() << why;
  TempDir dir;
  const std::string study = dir.file("study.json"), out = dir.file("study");
  itorl::core::write_file_atomic(
      study, R"({"name": "full", "methods": ["track"], "tasks": ["maze/single/noobs/coord"],
                 "seeds": [1], "config": {"suite": {"preset": "tiny"}, "threads": 1}})");
  const auto r = itorl::testing::run_itorl("study " + study + " --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string table = itorl::core::read_file(out + "/table.md");
  // The run folders are copied in without their demo files (only the tables are rewritten).
  const Outcome o = on_small_disk(
      dir, "tables", 4096,
      "cp -a " + out + " \"$DISK/study\" && find \"$DISK/study\" -name demos.h5 -delete", 0,
      std::string(ITORL_EXE) + " study " + study + " --table --out \"$DISK/study\"");
  ASSERT_NE(o.code, 97) << "the disk could not be mounted";
  EXPECT_EQ(o.code, 1) << o.out;
  EXPECT_NE(o.out.find("itorl: error: " + dir.file("tables.disk") + "/study/"), std::string::npos)
      << o.out;
  EXPECT_NE(o.out.find("the disk is full"), std::string::npos) << o.out;
  expect_whole(o.kept, "tables");
  EXPECT_EQ(itorl::core::read_file(o.kept + "/study/table.md"), table);
}
