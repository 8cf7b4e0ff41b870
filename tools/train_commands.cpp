// itorl train / eval: the torch side of the command line.

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <cxxopts.hpp>

#include "algos/evaluator.h"
#include "algos/trainer.h"
#include "core/atomic_file.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "core/progress.h"
#include "envs/task_suite.h"
#include "tools/commands.h"
#include "tools/config_schema.h"

namespace itorl::tools {
namespace fs = std::filesystem;

namespace {

cxxopts::ParseResult parse_args(cxxopts::Options& options, const std::string& command,
                                const std::vector<std::string>& args) {
  std::vector<const char*> argv{command.c_str()};
  for (const auto& a : args) argv.push_back(a.c_str());
  try {
    return options.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const cxxopts::exceptions::exception& e) {
    throw core::Error("", command, std::string(e.what()) + " (see itorl " + command + " --help)");
  }
}

void on_signal(int) { algos::stop_requested().store(true); }

// The run's demos: the file named by `demos`, or the suite generated from the config's seed.
std::shared_ptr<core::DemoSet> run_demos(const core::Config& config) {
  const auto file = config.get<std::string>("demos");
  if (!file.empty()) return std::make_shared<core::DemoSet>(core::read_demo_file(file));
  const auto suite = envs::make_suite(config.at("suite").get<envs::SuiteOptions>(), config.at("maze"));
  core::Progress progress("demos " + suite->name(), 0, "demos", 2.0);
  auto set = std::make_shared<core::DemoSet>(suite->generate(config.get<uint64_t>("seed"), &progress));
  progress.finish();
  return set;
}

void print_eval(const nlohmann::json& eval) {
  for (const char* split : {"seen", "new_demo", "new_map"})
    if (eval.contains(split))
      std::printf("  %-9s success %.3f  (%d episodes, mean length %.1f)\n", split,
                  eval[split]["success"].get<double>(), eval[split]["episodes"].get<int>(),
                  eval[split]["length"].get<double>());
}

}  // namespace

int command_train(const std::vector<std::string>& args) {
  cxxopts::Options options("itorl train", "Train a method (DAAC) on a suite's demos.");
  options.add_options()("config", "JSON config file", cxxopts::value<std::string>())(
      "run", "run folder (config.json, metrics.csv, eval/, checkpoints/)", cxxopts::value<std::string>())(
      "set", "override a config key: key=value (repeatable)", cxxopts::value<std::vector<std::string>>())(
      "resume", "continue the run from its own config.json and latest checkpoint")("h,help", "show this help");
  const auto r = parse_args(options, "train", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  if (!r.count("run")) throw core::Error("", "train", "missing --run (see itorl train --help)");
  const std::string run = r["run"].as<std::string>();
  std::vector<std::string> sets;
  if (r.count("set")) sets = r["set"].as<std::vector<std::string>>();
  const bool resume = r.count("resume") > 0;
  const std::string run_config = run + "/config.json";
  if (resume && r.count("config"))
    throw core::Error("", "--config", "a resumed run uses its own config.json; give --set to change a key");
  if (!resume && fs::exists(run + "/checkpoints/latest.pt"))
    throw core::Error(run, "", "this run has a checkpoint: add --resume to continue it, or choose another --run");
  core::Config config =
      load_config(resume ? run_config : (r.count("config") ? r["config"].as<std::string>() : ""), sets);

  fs::create_directories(run);
  const auto demos = run_demos(config);
  if (!resume) {
    core::write_file_atomic(run_config, config.values().dump(2) + "\n");
    core::write_demo_file(run + "/demos.h5", *demos);
  }
  algos::Trainer trainer(config.values(), demos, run);
  const auto [actor_params, critic_params] = trainer.parameter_counts();
  std::printf("method %s on %s: actor %lld parameters, critic %lld parameters (x2, plus targets)\n",
              config.get<std::string>("method").c_str(), demos->spec.suite.c_str(),
              static_cast<long long>(actor_params), static_cast<long long>(critic_params));
  std::printf("demos: %zu train, %zu new_demo, %zu new_map; run folder %s\n", demos->indices("train").size(),
              demos->indices("new_demo").size(), demos->indices("new_map").size(), run.c_str());
  if (resume) {
    trainer.resume();
    std::printf("resumed at %lld env steps\n", static_cast<long long>(trainer.env_steps()));
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const nlohmann::json eval = trainer.run();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (algos::stop_requested().load()) {
    std::printf("stopped at %lld env steps; checkpoint written. Continue with: itorl train --run %s --resume\n",
                static_cast<long long>(trainer.env_steps()), run.c_str());
    return 0;
  }
  std::printf("finished at %lld env steps\n", static_cast<long long>(trainer.env_steps()));
  print_eval(eval);
  return 0;
}

int command_eval(const std::vector<std::string>& args) {
  cxxopts::Options options("itorl eval", "Evaluate a trained run on its seen, new_demo and new_map demos.");
  options.add_options()("run", "run folder", cxxopts::value<std::string>())(
      "split", "only this split: seen, new_demo or new_map", cxxopts::value<std::string>())(
      "episodes", "at most this many episodes per split", cxxopts::value<int>())(
      "threads", "threads", cxxopts::value<int>())("h,help", "show this help");
  const auto r = parse_args(options, "eval", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  if (!r.count("run")) throw core::Error("", "eval", "missing --run (see itorl eval --help)");
  const std::string run = r["run"].as<std::string>();
  std::vector<std::string> sets;
  if (r.count("episodes")) sets.push_back("eval.episodes=" + std::to_string(r["episodes"].as<int>()));
  if (r.count("threads")) sets.push_back("threads=" + std::to_string(r["threads"].as<int>()));
  const core::Config config = load_config(run + "/config.json", sets);
  std::string split;
  if (r.count("split")) {
    split = r["split"].as<std::string>();
    if (split != "seen" && split != "new_demo" && split != "new_map")
      throw core::Error("", "--split", "expected seen, new_demo or new_map, got '" + split + "'");
  }
  torch::set_num_threads(config.get<int>("threads"));
  const core::DemoSet demos = core::read_demo_file(run + "/demos.h5");
  const auto suite = envs::make_suite(demos.spec, run + "/demos.h5");
  auto actor = algos::make_run_actor(config.values(), demos);
  algos::load_actor(run + "/checkpoints/latest.pt", *actor);
  const auto results = algos::evaluate(*actor, *suite, demos, config.at("eval").get<algos::EvalOptions>(),
                                       config.get<int>("threads"), split);
  if (results.empty()) throw core::Error(run + "/demos.h5", "split", "no demos in split '" + split + "'");
  std::printf("%s\n", run.c_str());
  print_eval(algos::to_json(results, 0));
  return 0;
}

}  // namespace itorl::tools
