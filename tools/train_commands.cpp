// itorl train: argument parsing around the run layer's experiment::train_run.

#include <signal.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include <cxxopts.hpp>

#include "tools/cli_args.h"

#include "algos/process_group.h"
#include "algos/trainer.h"
#include "core/error.h"
#include "envs/registry.h"
#include "experiment/config_schema.h"
#include "experiment/train_run.h"
#include "tools/commands.h"
#include "tools/rank_launcher.h"

namespace itorl::tools {
using namespace experiment;  // the run layer, which the command line parses and prints around

namespace {

void on_signal(int) { algos::stop_requested().store(true); }

// `args` without --ranks and its value (the launcher's children learn it from WORLD_SIZE).
std::vector<std::string> without_ranks(const std::vector<std::string>& args) {
  std::vector<std::string> out;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--ranks") {
      ++i;
      continue;
    }
    if (args[i].rfind("--ranks=", 0) == 0) continue;
    out.push_back(args[i]);
  }
  return out;
}

}  // namespace

int command_train(const std::vector<std::string>& args) {
  cxxopts::Options options("itorl train",
                           "Train a method (daac, a baseline or an ablation) on a suite's demos.");
  options.add_options()("config", "JSON config file", cxxopts::value<std::string>())(
      "run", "run folder (config.json, metrics.csv, eval/, checkpoints/)",
      cxxopts::value<std::string>())("set", "override a config key: key=value (repeatable)",
                                     cxxopts::value<std::vector<std::string>>())(
      "resume", "continue the run from its own config.json and latest checkpoint")(
      "minutes", "train at most this many more minutes in this sitting", cxxopts::value<double>())(
      "plugin", "load architectures from this shared library (repeatable)",
      cxxopts::value<std::vector<std::string>>())(
      "ranks",
      "data-parallel processes on this machine (the config key `ranks`; torchrun's RANK, "
      "WORLD_SIZE, MASTER_ADDR, MASTER_PORT in the environment join a group instead)",
      cxxopts::value<int>())("h,help", "show this help");
  const auto r = parse_args(options, "train", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  // From the start: a stop request during set-up (demo generation, resume) is honoured as soon
  // as training begins, with a checkpoint, rather than killing the process.
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  // A hang-up too, unless this process was started to ignore it (nohup).
  if (std::signal(SIGHUP, SIG_IGN) != SIG_IGN) std::signal(SIGHUP, on_signal);
  // `itorl suite` starts its runs with these signals blocked, so one sent while this process
  // loaded waited for the handlers above instead of killing it without a checkpoint.
  const sigset_t stop = stop_signals();
  sigprocmask(SIG_UNBLOCK, &stop, nullptr);
  if (!r.count("run")) throw core::Error("", "train", "missing --run (see itorl train --help)");
  const std::string run = r["run"].as<std::string>();
  std::vector<std::string> sets;
  if (r.count("set")) sets = r["set"].as<std::vector<std::string>>();
  const bool resume = r.count("resume") > 0;
  const std::string run_config = run + "/config.json";
  if (resume && r.count("config"))
    throw core::Error("", "--config",
                      "a resumed run uses its own config.json; give --set to change a key");
  check_run_folder(run, resume);  // before the config's own errors
  std::vector<std::string> plugins;
  if (r.count("plugin")) plugins = r["plugin"].as<std::vector<std::string>>();
  // One rank of a data-parallel run, if torchrun's variables (or the launcher's) say so: its
  // WORLD_SIZE is the config's `ranks` unless --ranks says otherwise (train_run refuses that).
  const auto group_spec = algos::ProcessGroupSpec::from_environment();
  if (r.count("ranks")) {
    const int n = r["ranks"].as<int>();
    if (n < 1) throw core::Error("", "--ranks", "must be at least 1");
    sets.push_back("ranks=" + std::to_string(n));
  } else if (group_spec) {
    sets.push_back("ranks=" + std::to_string(group_spec->world_size));
  }
  core::Config config =
      resume ? load_run_config(run_config, sets, plugins)
             : load_config(r.count("config") ? r["config"].as<std::string>() : "", sets, plugins);
  check_config(config);  // the suite, its domain section and the networks, before any output
  // Neither a config nor a preset: the defaults may be a paper-size run nobody asked for.
  if (!resume && !r.count("config"))
    refuse_unchosen_run_size(
        config, sets, [](const std::string& p) { return "--set suite.preset=" + p; },
        "--config FILE.json (benchmarks/configs/quickstart.json: 15 minutes)");
  TrainRunOptions run_options;
  run_options.resume = resume;
  if (r.count("minutes")) run_options.sitting_minutes = r["minutes"].as<double>();
  run_options.launch_ranks = [&](int n) {
    double timeout = 60;
    if (const char* t = std::getenv("ITORL_RANK_TIMEOUT"); t && *t) timeout = std::atof(t);
    return launch_ranks(n, without_ranks(args), timeout > 0 ? timeout : 60);
  };
  return train_run(std::move(config), run, run_options).exit_code;
}

}  // namespace itorl::tools
