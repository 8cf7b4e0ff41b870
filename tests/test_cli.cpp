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
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/canvas.h"
#include "core/demo_file.h"
#include "core/json_text.h"
#include "core/metrics.h"
#include "tests/test_support.h"

using itorl::testing::count_files;
using itorl::testing::run_itorl;
using itorl::testing::run_with_failpoints;
using itorl::testing::TempDir;

namespace {
int lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }
}  // namespace

TEST(Cli, DemosInfoAndRenderWork) {
  TempDir dir;
  const std::string demos = dir.file("demos.h5");
  auto r = run_itorl("demos --suite maze/multi/obs/coord --preset tiny --out " + demos +
                     " --set seed=3");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("new_map"), std::string::npos) << r.out;
  r = run_itorl("info " + demos);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("maze/multi/obs/coord"), std::string::npos);
  EXPECT_NE(r.out.find("train (seen)"), std::string::npos) << r.out;  // the file's name, eval's
  // The file says how to make it again.
  EXPECT_NE(r.out.find("made by          itorl demos --suite maze/multi/obs/coord --preset tiny "
                       "--set seed=3 --set suite.maps=3"),
            std::string::npos)
      << r.out;
  // Every observation dimension's mean and std on the train split (10: 8 rays, x, y).
  EXPECT_NE(r.out.find("observations on the train split"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("s[9]"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("s[10]"), std::string::npos) << r.out;
  EXPECT_EQ(itorl::core::read_demo_file(demos).demos.size(), 3u * 4 + 2);
  r = run_itorl("render --demos " + demos + " --index 3 --obstacles 1 --replay --out " +
                dir.file("d.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  r = run_itorl("render --demos " + demos + " --index 0 --out " + dir.file("d.svg"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_GT(std::filesystem::file_size(dir.file("d.png")), 1000u);
  EXPECT_NE(itorl::core::read_file(dir.file("d.svg")).find("<svg"), std::string::npos);
  EXPECT_EQ(count_files(dir.path()), 3);
}

TEST(Cli, ConfigFileAndSetAreApplied) {
  TempDir dir;
  itorl::core::write_file_atomic(
      dir.file("c.json"), R"({"suite": {"name": "maze/single/noobs/nocoord", "preset": "tiny"}})");
  const auto r = run_itorl("demos --config " + dir.file("c.json") +
                           " --set suite.train_demos_per_map=4 --out " + dir.file("d.h5"));
  ASSERT_EQ(r.code, 0) << r.out;
  const auto set = itorl::core::read_demo_file(dir.file("d.h5"));
  EXPECT_EQ(set.spec.suite, "maze/single/noobs/nocoord");
  EXPECT_EQ(set.spec.observation_dim, 8);
  EXPECT_EQ(set.indices("train").size(), 4u);
}

TEST(Cli, BadInputGivesOneLineErrorAndNoOutput) {
  TempDir dir;
  const std::string out = dir.file("d.h5");
  struct Case {
    std::string args, expect;
  } cases[] = {
      {"demos --suite maze/single/foo/coord --out " + out, "unknown suite"},
      {"demos --suite maze/single/obs/coord --set maze.view_lenght=2 --out " + out,
       "did you mean 'maze.view_length'"},
      {"demos --suite maze/single/obs/coord --set maze.cells=abc --out " + out,
       "expected an integer"},
      {"demos --suite maze/single/obs/coord --preset tiny --out " + dir.file("no/such/dir/d.h5"),
       "does not exist"},
      {"demos --suite maze/single/obs/coord", "missing --out"},
      {"info " + dir.file("missing.h5"), "no such file"},
      {"frobnicate", "unknown command"},
      {"demos --bogus 1 --out " + out, "bogus"},
  };
  for (const auto& c : cases) {
    const auto r = run_itorl(c.args);
    EXPECT_NE(r.code, 0) << c.args;
    EXPECT_NE(r.out.find(c.expect), std::string::npos) << c.args << " -> " << r.out;
    EXPECT_EQ(r.out.find("itorl: error: "), 0u) << r.out;
    if (c.expect != "unknown command") {
      EXPECT_EQ(lines(r.out), 1) << r.out;
    }
  }
  EXPECT_EQ(count_files(dir.path()), 0);
}

TEST(Cli, MalformedDemoFileIsReportedWithItsName) {
  TempDir dir;
  itorl::core::write_file_atomic(dir.file("bad.h5"), "not hdf5");
  auto r = run_itorl("info " + dir.file("bad.h5"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find(dir.file("bad.h5") + ": not an HDF5 file"), std::string::npos) << r.out;
  r = run_itorl("render --demos " + dir.file("bad.h5") + " --out " + dir.file("x.png"));
  EXPECT_EQ(r.code, 1);
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.png")));
}

// A damaged file that passes the reader's checks and still makes libhdf5 fault (found by
// fuzz_demo_file, tests/fuzz/third_party/): one error line naming it, exit code 1, not a
// segfault (core/fatal_signal.h).
TEST(Cli, ADemoFileThatCrashesLibhdf5IsAnErrorNamingItNotASegfault) {
  const std::string file = std::string(ITORL_SOURCE_DIR) +
                           "/tests/fuzz/third_party/fuzz_demo_file-hdf5-H5VM_memcpyvv-segv";
  const auto r = run_itorl("info " + file);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("itorl: error: " + file + ": "), std::string::npos) << r.out;
  EXPECT_EQ(lines(r.out), 1) << r.out;
}

TEST(Cli, RenderRefusesBadIndexAndFormat) {
  TempDir dir;
  const std::string demos = dir.file("demos.h5");
  ASSERT_EQ(run_itorl("demos --suite maze/single/obs/coord --preset tiny --out " + demos).code, 0);
  auto r = run_itorl("render --demos " + demos + " --index 99 --out " + dir.file("x.png"));
  EXPECT_NE(r.out.find("--index"), std::string::npos) << r.out;
  r = run_itorl("render --demos " + demos + " --out " + dir.file("x.gif"));
  EXPECT_NE(r.out.find("unknown picture format"), std::string::npos) << r.out;
  EXPECT_EQ(count_files(dir.path()), 1);
}

TEST(Cli, FileWhoseDimensionsDisagreeWithItsSuiteIsRefused) {
  TempDir dir;
  const std::string demos = dir.file("demos.h5");
  ASSERT_EQ(run_itorl("demos --suite maze/single/obs/coord --preset tiny --out " + demos).code, 0);
  auto set = itorl::core::read_demo_file(demos);
  set.spec.feature_dim = 1;
  set.spec.feature_names = {"x"};
  for (auto& d : set.demos) d.features = d.features.leftCols(1).eval();
  itorl::core::write_demo_file(demos, set);
  const auto r = run_itorl("render --demos " + demos + " --out " + dir.file("x.png"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find(demos + ": feature_dim: expected 2"), std::string::npos) << r.out;

  set.spec.feature_dim = 2;
  set.spec.feature_names = {"x", "y"};
  for (auto& d : set.demos) d.features = itorl::core::MatrixRF::Zero(d.features.rows(), 2);
  set.spec.env_options["view_length"] = -1.0;
  itorl::core::write_demo_file(demos, set);
  const auto r2 = run_itorl("render --demos " + demos + " --out " + dir.file("x.png"));
  EXPECT_NE(r2.out.find(demos + ": env_options: maze.view_length"), std::string::npos) << r2.out;
}

TEST(Cli, ObstacleOptionsAreCheckedBeforeGenerating) {
  TempDir dir;
  const auto r = run_itorl(
      "demos --suite maze/single/obs/coord --preset tiny --set maze.obstacle.near_side=1.001 "
      "--out " +
      dir.file("d.h5"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("maze.obstacle"), std::string::npos) << r.out;
  EXPECT_EQ(count_files(dir.path()), 0);
}

namespace {
const std::string kTinyTrain =
    " --set suite.preset=tiny --set threads=1 --set train.envs=4 --set train.warmup_steps=40"
    " --set train.eval_every=80 --set eval.episodes=2 --set eval.envs=2 --set actor.embed=16 --set "
    "actor.heads=2"
    " --set actor.cross_layers=1 --set actor.encoder_layers=1 --set critic.embed=16 --set "
    "critic.heads=2"
    " --set critic.cross_layers=1 --set critic.encoder_layers=1 --set sac.batch_size=40";
}  // namespace

TEST(Cli, TrainWithNeitherConfigNorPresetRefusesToStartAPaperSizeRun) {
  TempDir dir;
  auto r = run_itorl("train --run " + dir.file("run"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("neither a config file nor suite.preset"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("preset paper"), std::string::npos) << r.out;
  // It offers the domain's presets that are whole small runs, with how long they take.
  EXPECT_NE(r.out.find("--set suite.preset=tiny (about a minute on one core)"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("--set suite.preset=small (about 15 minutes on one core)"),
            std::string::npos)
      << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir.file("run"))) << "nothing is written";
  // Naming a preset is enough: the run starts (and is stopped at once by its step budget).
  r = run_itorl("train --run " + dir.file("run") + kTinyTrain + " --set train.env_steps=40");
  EXPECT_EQ(r.code, 0) << r.out;
}

TEST(Cli, ARunsConfigDescribesTheDemoFileItTrainsOn) {
  TempDir dir;
  std::filesystem::create_directories(dir.file("cfg"));
  ASSERT_EQ(
      run_itorl("demos --suite maze/multi/obs/coord --preset tiny --out " + dir.file("cfg/d.h5"))
          .code,
      0);
  // A config naming another suite than the file's is refused, both named, nothing written.
  itorl::core::write_file_atomic(
      dir.file("cfg/wrong.json"),
      R"({"demos": "d.h5", "suite": {"name": "maze/multi/noobs/coord", "preset": "tiny"}})");
  auto r = run_itorl("train --config " + dir.file("cfg/wrong.json") + " --run " + dir.file("run"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(
      r.out.find("holds maze/multi/obs/coord demos, but suite.name is maze/multi/noobs/coord"),
      std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find(dir.file("cfg/d.h5")), std::string::npos) << r.out;  // found beside it
  EXPECT_FALSE(std::filesystem::exists(dir.file("run")));
  // The right suite at preset small (12 maps of 5): config.json records the file's tiny sizes
  // and its absolute path.
  itorl::core::write_file_atomic(
      dir.file("cfg/right.json"),
      R"({"demos": "d.h5", "suite": {"name": "maze/multi/obs/coord", "preset": "small"}})");
  std::string tiny = kTinyTrain;  // its networks and budget, not its preset
  tiny.erase(tiny.find(" --set suite.preset=tiny"), std::string(" --set suite.preset=tiny").size());
  r = run_itorl("train --config " + dir.file("cfg/right.json") + " --run " + dir.file("run") +
                tiny + " --set train.env_steps=40");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("suite.maps 12 -> 3"), std::string::npos) << r.out;
  std::ifstream in(dir.file("run/config.json"));
  const nlohmann::json c = nlohmann::json::parse(in);
  EXPECT_EQ(c["demos"].get<std::string>(), dir.file("cfg/d.h5"));
  EXPECT_EQ(c["suite"]["maps"].get<int>(), 3) << c["suite"].dump();
  EXPECT_EQ(c["suite"]["train_demos_per_map"].get<int>(), 3) << c["suite"].dump();
  EXPECT_EQ(c["suite"]["new_maps"].get<int>(), 1) << c["suite"].dump();
  EXPECT_EQ(c["suite"]["new_map_demos"].get<int>(), 2) << c["suite"].dump();
}

TEST(Cli, AnEnvOptionTheDemoFilePredatesTakesTheDefaultTheEnvIsRebuiltWith) {
  // A file written before control.reacher_velocity_horizon existed: its env is rebuilt with the
  // domain's default (0, off), so the run's config.json must say 0, not the 0.1 that was set.
  TempDir dir;
  ASSERT_EQ(
      run_itorl("demos --suite control/reacher --preset tiny --out " + dir.file("new.h5")).code, 0);
  itorl::core::DemoSet set = itorl::core::read_demo_file(dir.file("new.h5"));
  ASSERT_TRUE(set.spec.env_options.contains("reacher_velocity_horizon"));
  set.spec.env_options.erase("reacher_velocity_horizon");  // and its columns, as such a file had
  set.spec.feature_dim = 2;
  set.spec.feature_names.resize(2);
  for (auto& d : set.demos) d.features = d.features.leftCols(2).eval();
  itorl::core::write_demo_file(dir.file("old.h5"), set);
  const auto r =
      run_itorl("train --run " + dir.file("run") + kTinyTrain +
                " --set train.env_steps=40 --set suite.name=control/reacher --set demos=" +
                dir.file("old.h5") + " --set control.reacher_velocity_horizon=0.1");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("control.reacher_velocity_horizon 0.1 -> 0.0 (the file predates the key"),
            std::string::npos)
      << r.out;
  std::ifstream in(dir.file("run/config.json"));
  const nlohmann::json c = nlohmann::json::parse(in);
  EXPECT_EQ(c["control"]["reacher_velocity_horizon"].get<double>(), 0.0) << c["control"].dump();
  // Evaluated on the demos of today's layout (4 feature columns): said, not refused, since no
  // actor reads the features.
  const auto e = run_itorl("eval --run " + dir.file("run") + " --demos " + dir.file("new.h5"));
  EXPECT_EQ(e.code, 0) << e.out;
  EXPECT_NE(e.out.find("features 4 (run: 2)"), std::string::npos) << e.out;
}

TEST(Cli, AKeyInsideAnEnvOptionsObjectTheDemoFilePredatesTakesTheDefaultToo) {
  TempDir dir;
  ASSERT_EQ(
      run_itorl("demos --suite maze/multi/obs/coord --preset tiny --out " + dir.file("new.h5"))
          .code,
      0);
  itorl::core::DemoSet set = itorl::core::read_demo_file(dir.file("new.h5"));
  ASSERT_TRUE(set.spec.env_options["obstacle"].contains("extent"));
  set.spec.env_options["obstacle"].erase("extent");  // written before the key existed
  itorl::core::write_demo_file(dir.file("old.h5"), set);
  const auto r =
      run_itorl("train --run " + dir.file("run") + kTinyTrain +
                " --set train.env_steps=40 --set suite.name=maze/multi/obs/coord" +
                " --set demos=" + dir.file("old.h5") + " --set maze.obstacle.extent=centred");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("maze.obstacle.extent \"centred\" -> \"forward\" (the file predates"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("maze.obstacle {"), std::string::npos) << r.out;  // leaves, not objects
  std::ifstream in(dir.file("run/config.json"));
  const nlohmann::json c = nlohmann::json::parse(in);
  EXPECT_EQ(c["maze"]["obstacle"]["extent"].get<std::string>(), "forward") << c["maze"].dump();
}

TEST(Cli, AKeyOfANetworkTheMethodDoesNotHaveSaysSo) {
  TempDir dir;
  auto r = run_itorl("train --run " + dir.file("run") +
                     " --set method=trans_bc --set suite.preset=tiny --set critic.embed=32");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("critic.embed: method trans_bc has no critic"), std::string::npos) << r.out;
  r = run_itorl("train --run " + dir.file("run") +
                " --set method=track --set suite.preset=tiny --set actor.heads=2");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("actor.heads: method track has no networks"), std::string::npos) << r.out;
  // A real network's key, misspelt, is still a typo with its nearest key.
  r = run_itorl("train --run " + dir.file("run") + " --set suite.preset=tiny --set actor.head=2");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("did you mean 'actor.heads'"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir.file("run")));
}

TEST(Cli, TrainEvalRenderPlotAndResume) {
  TempDir dir;
  const std::string run = dir.file("run");
  auto r = run_itorl("train --run " + run + kTinyTrain + " --set train.env_steps=80");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("parameters"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("seen"), std::string::npos) << r.out;
  for (const char* f :
       {"config.json", "demos.h5", "metrics.csv", "eval/80.json", "checkpoints/latest.pt"})
    EXPECT_TRUE(std::filesystem::exists(run + "/" + f)) << f;
  // Training into a run that has a checkpoint needs --resume.
  r = run_itorl("train --run " + run + kTinyTrain);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("--resume"), std::string::npos) << r.out;
  r = run_itorl("train --run " + run + " --resume --set train.env_steps=160");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("resumed at 80 env steps"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(run + "/eval/160.json"));
  // The run is finished: resumed with the same budget it says so and writes nothing.
  const std::string metrics = itorl::core::read_file(run + "/metrics.csv"),
                    final_json = itorl::core::read_file(run + "/final.json");
  r = run_itorl("train --run " + run + " --resume --set train.env_steps=160");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("this run finished at 160 env steps"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("seen"), std::string::npos) << r.out;  // its final evaluation
  EXPECT_EQ(itorl::core::read_file(run + "/metrics.csv"), metrics);
  EXPECT_EQ(itorl::core::read_file(run + "/final.json"), final_json);
  r = run_itorl("eval --run " + run + " --split new_demo --out " + dir.file("e.json"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("new_demo  success"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("seen"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("checkpoint at 160 env steps"), std::string::npos) << r.out;
  {
    std::ifstream in(dir.file("e.json"));
    const nlohmann::json e = nlohmann::json::parse(in);
    EXPECT_EQ(e["env_steps"].get<int64_t>(), 160) << e.dump();
    EXPECT_TRUE(e.contains("new_demo")) << e.dump();
    EXPECT_FALSE(e.contains("seen")) << e.dump();
  }
  // One CSV row per episode, whose outcomes add up to the evaluation's counts.
  r = run_itorl("eval --run " + run + " --split new_demo --out " + dir.file("e3.json") +
                " --episodes-out " + dir.file("episodes.csv"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("out of time"), std::string::npos) << r.out;
  {
    std::ifstream in(dir.file("e3.json"));
    const nlohmann::json e = nlohmann::json::parse(in)["new_demo"];
    std::ifstream csv(dir.file("episodes.csv"));
    std::string line;
    std::getline(csv, line);
    EXPECT_EQ(line,
              "split,episode,demo,map_id,demo_steps,outcome,steps,return,reached,final_distance,"
              "other_end_distance");
    int rows = 0, success = 0, dead = 0, time_limit = 0;
    while (std::getline(csv, line)) {
      std::vector<std::string> cells;
      std::stringstream row(line);
      for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
      if (!line.empty() && line.back() == ',') cells.emplace_back();  // an empty last cell
      ASSERT_EQ(cells.size(), 11u) << line;
      EXPECT_FALSE(cells[10].empty()) << "the one map has other training demos: " << line;
      EXPECT_EQ(cells[0], "new_demo") << line;
      EXPECT_EQ(std::stoi(cells[1]), rows) << "episodes in order: " << line;
      success += cells[5] == "success";
      dead += cells[5] == "dead";
      time_limit += cells[5] == "time_limit";
      ++rows;
    }
    EXPECT_EQ(rows, e["episodes"].get<int>());
    EXPECT_EQ(success, std::lround(e["success"].get<double>() * rows));
    EXPECT_EQ(dead, e["dead"].get<int>());
    EXPECT_EQ(time_limit, e["time_limit"].get<int>());
    // benchmarks/episodes_table.awk tabulates the file: the split's row gives its episodes.
    const std::string awk = "awk -f " + std::string(ITORL_SOURCE_DIR) +
                            "/benchmarks/episodes_table.awk " + dir.file("episodes.csv");
    FILE* pipe = popen(awk.c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    std::string table;
    for (char buffer[512]; std::fgets(buffer, sizeof buffer, pipe);) table += buffer;
    EXPECT_EQ(pclose(pipe), 0) << table;
    EXPECT_NE(table.find("| new_demo | " + std::to_string(rows) + " |"), std::string::npos)
        << table;
  }
  r = run_itorl("eval --run " + run + " --offset-sweep 0:1:0.5 --episodes-out " +
                dir.file("sweep.csv"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("--episodes-out"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir.file("sweep.csv")));
  // Through --demos, its own demo file gives exactly the numbers of plain eval.
  r = run_itorl("eval --run " + run + " --split new_demo --demos " + run + "/demos.h5 --out " +
                dir.file("e2.json"));
  ASSERT_EQ(r.code, 0) << r.out;
  {
    std::ifstream a(dir.file("e.json")), b(dir.file("e2.json"));
    const nlohmann::json ja = nlohmann::json::parse(a), jb = nlohmann::json::parse(b);
    EXPECT_EQ(ja["new_demo"], jb["new_demo"]) << ja.dump() << "\n" << jb.dump();
    EXPECT_EQ(jb["demos"].get<std::string>(), run + "/demos.h5");
    // Its own file's splits are what they say they are.
    EXPECT_EQ(jb["splits_for_run"]["new_demo"], "new_demo") << jb.dump();
  }
  // Demos it never saw: the same suite from another seed (new maps of the task), evaluated and
  // drawn; a file of another domain is refused with both files named.
  ASSERT_EQ(run_itorl("demos --suite maze/single/noobs/coord --preset tiny --set seed=77 --out " +
                      dir.file("unseen.h5"))
                .code,
            0);
  r = run_itorl("eval --run " + run + " --demos " + dir.file("unseen.h5"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("on the demos of " + dir.file("unseen.h5")), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("seen      success"), std::string::npos) << r.out;
  // Another seed's single map: the file's "seen" demos are, for this run, of a new map.
  EXPECT_NE(r.out.find("unseen.h5's seen demos are, for this run, new_map"), std::string::npos)
      << r.out;
  r = run_itorl("render --run " + run + " --demos " + dir.file("unseen.h5") + " --index 1 --out " +
                dir.file("unseen.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir.file("unseen.png")));
  ASSERT_EQ(
      run_itorl("demos --suite control/reacher --preset tiny --out " + dir.file("arm.h5")).code, 0);
  r = run_itorl("eval --run " + run + " --demos " + dir.file("arm.h5"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find(dir.file("arm.h5")), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(run + "/demos.h5"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("another domain"), std::string::npos) << r.out;
  // A run that has not written its first checkpoint says so.
  std::filesystem::create_directories(dir.file("young"));
  for (const char* f : {"config.json", "demos.h5"})
    std::filesystem::copy_file(run + "/" + f, dir.file("young") + "/" + f);
  r = run_itorl("eval --run " + dir.file("young"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("no checkpoint yet"), std::string::npos) << r.out;
  r = run_itorl("render --run " + run + " --split new_demo --demo 0 --out " + dir.file("t.png") +
                " --attention " + dir.file("a.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir.file("a.png")));
  // --grid: itorl eval's episodes on the split spread over it, in one picture of their outcomes
  // (the split's 2 new demos: both episodes, side by side, 320 px each with 8 px between).
  r = run_itorl("render --run " + run + " --split new_demo --grid 2 --out " + dir.file("g.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("of 2 new_demo episodes succeeded (episodes 0 1 of itorl eval's 2)"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(itorl::core::png_size(dir.file("g.png")).x, 2 * 320 + 3 * 8);
  r = run_itorl("render --run " + run + " --grid 2 --demo 1 --out " + dir.file("g2.png"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("--demo"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir.file("g2.png")));
  r = run_itorl("plot --run " + run);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(run + "/plots/success.png"));
  // Two runs on the same pictures, one per split and loss.
  std::filesystem::create_directories(dir.file("other"));
  std::filesystem::copy_file(run + "/metrics.csv", dir.file("other/metrics.csv"));
  r = run_itorl("plot --run " + run + " --run " + dir.file("other") + " --out " + dir.file("cmp"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("(2 runs)"), std::string::npos) << r.out;
  for (const char* f : {"success_seen.png", "success_new_demo.png", "critic_loss.png"})
    EXPECT_TRUE(std::filesystem::exists(dir.file("cmp") + "/" + f)) << f;
  r = run_itorl("plot --run " + run + " --run " + dir.file("young"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("metrics.csv"), std::string::npos) << r.out;
  r = run_itorl("eval --run " + dir.file("nothing"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("config.json"), std::string::npos) << r.out;
}

TEST(Cli, ASecondTrainInARunFolderInUseIsRefusedAndAKilledSittingsTemporariesAreRemoved) {
  TempDir dir;
  const std::string run = dir.file("run");
  ASSERT_EQ(run_itorl("train --run " + run + kTinyTrain + " --set train.env_steps=80").code, 0);
  // What a SIGKILL during a checkpoint and an evaluation would leave.
  const std::vector<std::string> orphans = {run + "/checkpoints/latest.pt.tmp.99999.0",
                                            run + "/eval/80.json.tmp.99999.1"};
  for (const auto& f : orphans) itorl::core::write_file_atomic(f, "partial");
  {
    const int fd = open((run + "/.train.lock").c_str(), O_RDWR | O_CREAT, 0644);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(flock(fd, LOCK_EX), 0);  // as a running `itorl train` holds it
    const auto r = run_itorl("train --run " + run + " --resume --set train.env_steps=160");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.out.find("another `itorl train` is working in this run folder"), std::string::npos)
        << r.out;
    for (const auto& f : orphans)
      EXPECT_TRUE(std::filesystem::exists(f)) << f;  // not its to remove
    close(fd);
  }
  const auto r = run_itorl("train --run " + run + " --resume --set train.env_steps=160");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("removed 2 temporary file(s)"), std::string::npos) << r.out;
  for (const auto& f : orphans) EXPECT_FALSE(std::filesystem::exists(f)) << f;
}

TEST(Cli, ANonFiniteLossStopsTrainingWithADiagnosticAndKeepsTheLastGoodCheckpoint) {
  TempDir dir;
  const std::string run = dir.file("run");
  // Updates start after 40 warm-up steps, one per 4 env steps: update 25 at env step 140,
  // after the checkpoint at 80 and before the one at 160.
  auto r = run_with_failpoints("replay.nan_reward=25",
                               "train --run " + run + kTinyTrain +
                                   " --set train.env_steps=400 --set train.checkpoint_every=80");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("itorl: error: " + run + "/nonfinite.json: train: update 25"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("is NaN"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(env step 80) is kept"), std::string::npos) << r.out;
  const auto diagnostic = nlohmann::json::parse(itorl::core::read_file(run + "/nonfinite.json"));
  EXPECT_EQ(diagnostic.at("update").get<int>(), 25);
  EXPECT_EQ(diagnostic.at("last_checkpoint_env_steps").get<int>(), 80);
  EXPECT_EQ(diagnostic.at("batch").at("rewards").at("nonfinite").get<int>(), 1);
  // The checkpoint kept is the good one: it evaluates, and the run resumes from it.
  EXPECT_EQ(run_itorl("eval --run " + run + " --episodes 1").code, 0);
  r = run_itorl("train --run " + run + " --resume --set train.env_steps=160");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("resumed at 80 env steps"), std::string::npos) << r.out;
}

TEST(Cli, ARunKilledBeforeItsFinalJsonFinishesOnResumeWithTheRowsAnUninterruptedOneLogs) {
  // Killed once its final checkpoint (at the final evaluation's step) is written and before
  // final.json: the resumed sitting trained nothing, and used to evaluate that step again (a
  // second metrics row at 160 with no losses; KillTest's rare failure).
  TempDir dir;
  const std::string args =
      kTinyTrain + " --set train.env_steps=160 --set train.checkpoint_every=80";
  const std::string ref = dir.file("ref"), run = dir.file("run");
  ASSERT_EQ(run_itorl("train --run " + ref + args).code, 0);
  auto r = run_with_failpoints("run.kill_before_final", "train --run " + run + args);
  EXPECT_NE(r.code, 0) << r.out;
  ASSERT_FALSE(std::filesystem::exists(run + "/final.json")) << r.out;
  ASSERT_TRUE(std::filesystem::exists(run + "/eval/160.json")) << r.out;
  r = run_itorl("train --run " + run + " --resume");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("finished at 160 env steps"), std::string::npos) << r.out;
  const auto want = itorl::core::read_metrics_csv(ref + "/metrics.csv");
  const auto got = itorl::core::read_metrics_csv(run + "/metrics.csv");
  EXPECT_EQ(got.column("env_steps"), want.column("env_steps"));
  EXPECT_EQ(got.column("updates"), want.column("updates"));
  EXPECT_EQ(itorl::core::read_json_file(run + "/final.json"),
            itorl::core::read_json_file(ref + "/final.json"));
  EXPECT_EQ(itorl::core::read_file(run + "/eval/160.json"),
            itorl::core::read_file(ref + "/eval/160.json"));
}

TEST(Cli, AFinishedRunWritesItsFinalCheckpointOnce) {
  // Checkpoints at 80 and 160: a third write (the end's, of a state already on disk: it was
  // written twice, replay and all) would be killed halfway by the failpoint.
  TempDir dir;
  const auto r =
      run_with_failpoints("checkpoint.kill_mid_write=3",
                          "train --run " + dir.file("run") + kTinyTrain +
                              " --set train.env_steps=160 --set train.checkpoint_every=80");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir.file("run/final.json"))) << r.out;
}

TEST(Cli, ANonFiniteRewardFromTheEnvIsRefusedBeforeItEntersTheReplay) {
  TempDir dir;
  const auto r = run_with_failpoints(
      "collector.nan_reward=100",
      "train --run " + dir.file("run") + kTinyTrain + " --set train.env_steps=400");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("itorl: error: env: the reward of a step of env"), std::string::npos)
      << r.out;
}

TEST(Cli, FailpointsThatDoNotParseAreRefusedBeforeTheCommandRuns) {
  struct Case {
    std::string points, expect;
  } cases[] = {
      {"collector.nan_rewrd=3", "unknown failpoint 'collector.nan_rewrd' (expected one of"},
      {"trainer.hang=soon", "'trainer.hang=soon': expected trainer.hang=N with N a whole number"},
      {"replay.nan_reward=0", "expected replay.nan_reward=N with N a whole number from 1"},
      {"replay.nan_reward=5,", "unknown failpoint ''"},
  };
  for (const auto& c : cases) {
    const auto r = run_with_failpoints(c.points, "check --help");
    EXPECT_EQ(r.code, 1) << c.points << " -> " << r.out;
    EXPECT_EQ(r.out.rfind("itorl: error: ITORL_FAILPOINTS: ", 0), 0u) << r.out;
    EXPECT_NE(r.out.find(c.expect), std::string::npos) << c.points << " -> " << r.out;
    EXPECT_EQ(lines(r.out), 1) << r.out;
  }
  EXPECT_EQ(run_with_failpoints("trainer.hang=2,replay.nan_reward", "check --help").code, 0);
}

TEST(Cli, JsonNestedPastAHundredLevelsIsRefusedByEveryReaderInOneLine) {
  // 100 000 brackets: nlohmann parses them, but copying or printing the value recursed once per
  // level and crashed itorl with SIGSEGV.
  TempDir dir;
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  const std::string deep_file = dir.file("deep.json");
  itorl::core::write_file_atomic(deep_file, "{\"seed\": " + deep + "}");
  const std::string run = dir.file("run");
  std::filesystem::create_directories(run);
  itorl::core::write_file_atomic(run + "/config.json", deep);
  struct Case {
    std::string args, expect;
  } cases[] = {
      {"train --config " + deep_file + " --run " + dir.file("r1"),
       deep_file + ": invalid JSON at line 1, column 109: nested deeper than 100 levels"},
      {"train --run " + dir.file("r2") + kTinyTrain + " --set 'seed=" + deep.substr(99000, 2000) +
           "'",
       "--set: seed: invalid JSON at line 1, column 101: nested deeper than 100 levels"},
      {"study " + deep_file + " --list", deep_file + ": invalid JSON at line 1, column 109"},
      {"report --run " + run, run + "/config.json: invalid JSON at line 1, column 101"},
      {"eval --run " + run, run + "/config.json: invalid JSON at line 1, column 101"},
  };
  for (const auto& c : cases) {
    const auto r = run_itorl(c.args);
    EXPECT_EQ(r.code, 1) << c.args.substr(0, 80) << " -> " << r.out.substr(0, 300);
    EXPECT_EQ(r.out.rfind("itorl: error: " + c.expect, 0), 0u) << r.out.substr(0, 300);
    EXPECT_EQ(lines(r.out), 1) << r.out.substr(0, 300);
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("r1")));
  EXPECT_FALSE(std::filesystem::exists(dir.file("r2")));
}

TEST(Cli, ACheckpointPastTheFileSizeLimitIsAnErrorAndKeepsThePreviousOne) {
  TempDir dir;
  const std::string run = dir.file("run");
  // No event stream: its evaluation pictures (tens of kB, their size depends on the episodes)
  // must not reach the limit before the checkpoint does.
  ASSERT_EQ(run_itorl("train --run " + run + kTinyTrain +
                      " --set train.env_steps=80 --set train.tensorboard=false")
                .code,
            0);
  const std::string checkpoint = run + "/checkpoints/latest.pt";
  const std::string before = itorl::core::read_file(checkpoint);
  // The demos (about 80 kB) are written already; the next checkpoint does not fit in 60 kB.
  ASSERT_GT(before.size(), 61440u);
  const std::string cmd = "bash -c 'ulimit -f 60; exec " + std::string(ITORL_EXE) +
                          " train --run " + run + " --resume --set train.env_steps=160' 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buffer[4096];
  while (fgets(buffer, sizeof buffer, p)) out += buffer;
  const int status = pclose(p);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << status << "\n" << out;
  EXPECT_NE(out.find("itorl: error: " + checkpoint + ": cannot write: File too large"),
            std::string::npos)
      << out;
  EXPECT_EQ(itorl::core::read_file(checkpoint), before);  // the previous checkpoint, intact
  for (const auto& e : std::filesystem::recursive_directory_iterator(run))
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
  EXPECT_EQ(run_itorl("eval --run " + run + " --episodes 1").code, 0);
}

TEST(Cli, SigtermWritesACheckpointAndExitsCleanly) {
  TempDir dir;
  const std::string run = dir.file("run");
  const std::string cmd = std::string(ITORL_EXE) + " train --run " + run + kTinyTrain +
                          " --set train.env_steps=100000000 > " + dir.file("log") +
                          " 2>&1 & echo $!";
  FILE* p = popen(cmd.c_str(), "r");
  int pid = 0;
  ASSERT_EQ(fscanf(p, "%d", &pid), 1);
  pclose(p);
  // Wait until it trains (metrics appear after the first evaluation), then ask it to stop.
  for (int i = 0; i < 600 && !std::filesystem::exists(run + "/metrics.csv"); ++i) usleep(100000);
  ASSERT_TRUE(std::filesystem::exists(run + "/metrics.csv"));
  kill(pid, SIGTERM);
  int status = 0;
  for (int i = 0; i < 300; ++i) {
    if (waitpid(pid, &status, WNOHANG) == pid) break;
    usleep(100000);
  }
  const std::string log = itorl::core::read_file(dir.file("log"));
  EXPECT_NE(log.find("checkpoint written"), std::string::npos) << log;
  EXPECT_TRUE(std::filesystem::exists(run + "/checkpoints/latest.pt"));
  const auto r = run_itorl("train --run " + run + " --resume --set train.env_steps=10");
  EXPECT_EQ(r.code, 0) << r.out;
}
