// itorl train / eval: the torch side of the command line.

#include <signal.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>

#include <cxxopts.hpp>

#include "tools/cli_args.h"

#include "algos/evaluator.h"
#include "algos/methods.h"
#include "algos/policy.h"
#include "algos/policy_file.h"
#include "algos/process_group.h"
#include "algos/trainer.h"
#include "core/atomic_file.h"
#include "core/canvas.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "core/file_lock.h"
#include "core/line_plot.h"
#include "core/metrics.h"
#include "core/progress.h"
#include "envs/registry.h"
#include "tools/commands.h"
#include "tools/config_schema.h"
#include "tools/picture.h"
#include "tools/rank_launcher.h"

namespace itorl::tools {
namespace fs = std::filesystem;

namespace {

void on_signal(int) { algos::stop_requested().store(true); }

// The run's demos: the file named by `demos`, or the suite generated from the config's seed.
// Every rank makes them (the same from the same seed); only the first shows progress.
std::shared_ptr<core::DemoSet> run_demos(const core::Config& config, bool show_progress) {
  const auto file = config.get<std::string>("demos");
  if (!file.empty()) return std::make_shared<core::DemoSet>(core::read_demo_file(file));
  const auto suite = envs::make_suite(config.values());
  if (!show_progress)
    return std::make_shared<core::DemoSet>(suite->generate(config.get<uint64_t>("seed"), nullptr));
  core::Progress progress("demos " + suite->name(), 0, "demos", 2.0);
  auto set =
      std::make_shared<core::DemoSet>(suite->generate(config.get<uint64_t>("seed"), &progress));
  progress.finish();
  return set;
}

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

void print_eval(const nlohmann::json& eval) {
  for (const char* split : {"seen", "new_demo", "new_map"})
    if (eval.contains(split))
      std::printf("  %-9s success %.3f ± %.3f  (%d episodes, mean length %.1f)\n", split,
                  eval[split]["success"].get<double>(), eval[split].value("success_se", 0.0),
                  eval[split]["episodes"].get<int>(), eval[split]["length"].get<double>());
}

// Method `track` (algorithm "none"): nothing to train. The run folder gets what a trained run's
// has that applies to it (config.json, demos.h5, eval/0.json and final.json), so that `itorl
// suite`, `itorl eval` and the tables treat it as any finished run.
int evaluate_untrained(const core::Config& config, const std::string& run, bool resume) {
  fs::create_directories(run);
  const bool have_demos = resume && fs::exists(run + "/demos.h5");
  const auto demos = have_demos
                         ? std::make_shared<core::DemoSet>(core::read_demo_file(run + "/demos.h5"))
                         : run_demos(config, true);
  if (!have_demos) {
    core::write_file_atomic(run + "/config.json", config.values().dump(2) + "\n");
    core::write_demo_file(run + "/demos.h5", *demos);
  }
  std::printf(
      "method %s on %s: no networks, nothing learned (each step plays the action of the "
      "demo state nearest in feature space)\n",
      config.get<std::string>("method").c_str(), demos->spec.suite.c_str());
  std::printf("demos: %zu train, %zu new_demo, %zu new_map; run folder %s\n",
              demos->indices("train").size(), demos->indices("new_demo").size(),
              demos->indices("new_map").size(), run.c_str());
  const auto suite = envs::make_suite(demos->spec, run + "/demos.h5");
  algos::TrackPolicy policy;
  const auto results =
      algos::evaluate(policy, *suite, *demos, config.at("eval").get<algos::EvalOptions>(),
                      config.get<int>("threads"));
  const nlohmann::json eval = algos::to_json(results, 0);
  fs::create_directories(run + "/eval");
  core::write_file_atomic(run + "/eval/0.json", eval.dump(2) + "\n");
  core::write_file_atomic(run + "/final.json", eval.dump(2) + "\n");
  std::printf("evaluated (nothing to train)\n");
  print_eval(eval);
  return 0;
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
  if (!resume && fs::exists(run + "/checkpoints/latest.pt"))
    throw core::Error(
        run, "", "this run has a checkpoint: add --resume to continue it, or choose another --run");
  std::vector<std::string> plugins;
  if (r.count("plugin")) plugins = r["plugin"].as<std::vector<std::string>>();
  // One rank of a data-parallel run, if torchrun's variables (or the launcher's) say so.
  const auto group_spec = algos::ProcessGroupSpec::from_environment();
  if (r.count("ranks")) {
    const int n = r["ranks"].as<int>();
    if (n < 1) throw core::Error("", "--ranks", "must be at least 1");
    if (group_spec && n != group_spec->world_size)
      throw core::Error("", "--ranks",
                        "is " + std::to_string(n) + ", but WORLD_SIZE is " +
                            std::to_string(group_spec->world_size));
    sets.push_back("ranks=" + std::to_string(n));
  } else if (group_spec) {
    sets.push_back("ranks=" + std::to_string(group_spec->world_size));
  }
  core::Config config =
      load_config(resume ? run_config : (r.count("config") ? r["config"].as<std::string>() : ""),
                  sets, plugins);
  check_config(config);  // the suite, its domain section and the networks, before any output
  // One process per run folder: a second `itorl train` on it is refused. The launcher of ranks
  // started here holds it for its ranks; a rank 0 started otherwise (torchrun) holds it itself.
  std::optional<core::FileLock> lock;
  if (!group_spec || (group_spec->rank == 0 && !std::getenv("ITORL_STORE_HOSTED"))) {
    fs::create_directories(run);
    lock.emplace(run + "/.train.lock",
                 "another `itorl train` is working in this run folder (it holds .train.lock): "
                 "wait for it, or stop it (Ctrl-C writes a checkpoint) and continue with --resume");
    int removed = 0;  // what a SIGKILLed sitting was writing
    for (const char* sub : {"", "/checkpoints", "/eval", "/plots"})
      removed += core::remove_orphaned_temporaries(run + sub);
    if (removed > 0)
      std::fprintf(stderr, "itorl: removed %d temporary file(s) a killed sitting left in %s\n",
                   removed, run.c_str());
  }
  if (algos::method(config.get<std::string>("method")).algorithm == "none") {
    if (group_spec && group_spec->rank > 0) return 0;  // one process evaluates
    return evaluate_untrained(config, run, resume);
  }
  const int ranks = config.get<int>("ranks");
  if (!group_spec && ranks > 1) {
    double timeout = 60;
    if (const char* t = std::getenv("ITORL_RANK_TIMEOUT"); t && *t) timeout = std::atof(t);
    return launch_ranks(ranks, without_ranks(args), timeout > 0 ? timeout : 60);
  }
  const bool lead = !group_spec || group_spec->rank == 0;

  fs::create_directories(run);
  // A resumed run trains on the demos it started with (its own demos.h5).
  const auto demos = resume
                         ? std::make_shared<core::DemoSet>(core::read_demo_file(run + "/demos.h5"))
                         : run_demos(config, lead);
  if (!resume && lead) {
    core::write_file_atomic(run_config, config.values().dump(2) + "\n");
    core::write_demo_file(run + "/demos.h5", *demos);
  }
  std::shared_ptr<algos::ProcessGroup> group;
  if (group_spec && group_spec->world_size > 1)
    group = std::make_shared<algos::ProcessGroup>(*group_spec);
  algos::Trainer trainer(config.values(), demos, run, group);
  if (!lead) {
    // A rank > 0: trains in step with the others and writes its checkpoint files; rank 0
    // reports and writes everything else.
    if (resume) trainer.resume();
    if (r.count("minutes")) trainer.limit_sitting(r["minutes"].as<double>());
    trainer.run();
    return 0;
  }
  const auto [actor_params, critic_params] = trainer.parameter_counts();
  const std::string critic_text =
      critic_params > 0 ? config.get<std::string>("critic.arch") + " critic " +
                              std::to_string(critic_params) + " parameters (x2, plus targets)"
                        : "no critic";
  std::printf("method %s on %s: %s actor %lld parameters, %s\n",
              config.get<std::string>("method").c_str(), demos->spec.suite.c_str(),
              config.get<std::string>("actor.arch").c_str(), static_cast<long long>(actor_params),
              critic_text.c_str());
  std::printf("demos: %zu train, %zu new_demo, %zu new_map; run folder %s\n",
              demos->indices("train").size(), demos->indices("new_demo").size(),
              demos->indices("new_map").size(), run.c_str());
  if (group)
    std::printf("ranks: %d (this is rank 0: %d of the %d envs, %d of the %d batch's demos)\n",
                group->size(), (config.get<int>("train.envs") + group->size() - 1) / group->size(),
                config.get<int>("train.envs"),
                (config.get<int>("replay.demos_per_batch") + group->size() - 1) / group->size(),
                config.get<int>("replay.demos_per_batch"));
  if (resume) {
    trainer.resume();
    std::printf("resumed at %lld env steps, %.1f minutes trained\n",
                static_cast<long long>(trainer.env_steps()), trainer.elapsed_seconds() / 60.0);
  }
  if (r.count("minutes")) trainer.limit_sitting(r["minutes"].as<double>());
  const nlohmann::json eval = trainer.run();
  // The handlers stay: a stop request that comes once training is over (as the suite forwards
  // Ctrl-C to every run) must neither kill nor undo a finished run before final.json is written.
  if (!trainer.finished()) {
    std::printf(
        "%s at %lld env steps; checkpoint written. Continue with: itorl train --run %s "
        "--resume\n",
        algos::stop_requested().load() ? "stopped" : "sitting over",
        static_cast<long long>(trainer.env_steps()), run.c_str());
    if (!eval.empty()) print_eval(eval);
    return 0;
  }
  // The mark of a finished run (itorl suite skips it): the final evaluation.
  core::write_file_atomic(run + "/final.json", eval.dump(2) + "\n");
  std::printf("finished at %lld env steps\n", static_cast<long long>(trainer.env_steps()));
  print_eval(eval);
  return 0;
}

namespace {

// The offsets of --offset-sweep FROM:TO:STEP, TO included (within rounding).
std::vector<double> sweep_ranges(const std::string& text) {
  const auto fail = [&](const std::string& why) -> std::vector<double> {
    throw core::Error("", "--offset-sweep",
                      "expected FROM:TO:STEP (0:4:0.4), got '" + text + "': " + why);
  };
  double v[3];
  size_t at = 0;
  for (int i = 0; i < 3; ++i) {
    const size_t colon = i < 2 ? text.find(':', at) : text.size();
    if (colon == std::string::npos) return fail("three numbers with two colons");
    const std::string part = text.substr(at, colon - at);
    char* end = nullptr;
    v[i] = std::strtod(part.c_str(), &end);
    if (part.empty() || *end != '\0' || !std::isfinite(v[i])) return fail("'" + part + "'");
    at = colon + 1;
  }
  if (v[0] < 0 || v[1] < v[0]) return fail("need 0 <= FROM <= TO");
  if (!(v[2] > 0)) return fail("STEP must be > 0");
  const double n = std::floor((v[1] - v[0]) / v[2] + 1e-9);
  if (n > 1000) return fail("more than 1000 offsets");
  std::vector<double> out;
  for (int k = 0; k <= static_cast<int>(n); ++k) out.push_back(v[0] + k * v[2]);
  return out;
}

// The actor of a trained run, from its latest checkpoint; the env steps it was written at.
int64_t load_run_actor(const std::string& run, const core::Config& config, models::Actor& actor) {
  const std::string checkpoint = run + "/checkpoints/latest.pt";
  if (!fs::exists(checkpoint))
    throw core::Error(checkpoint, "",
                      "no checkpoint yet (the run has not reached train.checkpoint_every = " +
                          std::to_string(config.get<int64_t>("train.checkpoint_every")) +
                          " env steps, or was stopped before its first)");
  return algos::load_actor(checkpoint, actor);
}

}  // namespace

int command_eval(const std::vector<std::string>& args) {
  cxxopts::Options options("itorl eval",
                           "Evaluate a trained run on its seen, new_demo and new_map demos.");
  options.add_options()("run", "run folder", cxxopts::value<std::string>())(
      "split", "only this split: seen, new_demo or new_map", cxxopts::value<std::string>())(
      "episodes", "at most this many episodes per split", cxxopts::value<int>())(
      "threads", "threads", cxxopts::value<int>())(
      "start-offset",
      "start each episode at its demo's start plus an offset drawn uniformly from [-R, R] on "
      "each axis, drawn again when it lands on a wall (the config's eval.start_offset)",
      cxxopts::value<double>())(
      "offset-sweep",
      "evaluate at each start offset FROM, FROM+STEP, .., TO (e.g. 0:4:0.4); writes "
      "<run>/offset_sweep.json and <run>/plots/offset_sweep.png",
      cxxopts::value<std::string>())(
      "out", "also write the result as JSON to this file (the sweep's instead of the run's)",
      cxxopts::value<std::string>())(
      "demo-shift",
      "diagnostic: hand each episode's policy the demo K places further along its split (a "
      "policy that reads its demo fails; one that knows the task from the scene does not)",
      cxxopts::value<int>())("h,help", "show this help");
  const auto r = parse_args(options, "eval", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  if (!r.count("run")) throw core::Error("", "eval", "missing --run (see itorl eval --help)");
  const std::string run = r["run"].as<std::string>();
  if (r.count("start-offset") && r.count("offset-sweep"))
    throw core::Error("", "--offset-sweep", "give --start-offset or --offset-sweep, not both");
  std::vector<std::string> sets;
  if (r.count("episodes"))
    sets.push_back("eval.episodes=" + std::to_string(r["episodes"].as<int>()));
  if (r.count("threads")) sets.push_back("threads=" + std::to_string(r["threads"].as<int>()));
  const core::Config config = load_config(run + "/config.json", sets);
  std::string split;
  if (r.count("split")) {
    split = r["split"].as<std::string>();
    if (split != "seen" && split != "new_demo" && split != "new_map")
      throw core::Error("", "--split", "expected seen, new_demo or new_map, got '" + split + "'");
  }
  auto eval_options = config.at("eval").get<algos::EvalOptions>();
  if (r.count("demo-shift")) eval_options.demo_shift = r["demo-shift"].as<int>();
  if (r.count("start-offset")) {
    eval_options.start_offset = r["start-offset"].as<double>();
    if (!(eval_options.start_offset >= 0 && std::isfinite(eval_options.start_offset)))
      throw core::Error("", "--start-offset", "must be a finite range >= 0");
  }
  const std::vector<double> sweep = r.count("offset-sweep")
                                        ? sweep_ranges(r["offset-sweep"].as<std::string>())
                                        : std::vector<double>{eval_options.start_offset};
  torch::set_num_threads(config.get<int>("threads"));
  const core::DemoSet demos = core::read_demo_file(run + "/demos.h5");
  const auto suite = envs::make_suite(demos.spec, run + "/demos.h5");
  std::unique_ptr<algos::EvalPolicy> track;
  std::shared_ptr<models::Actor> actor;
  int64_t step = 0;  // what was evaluated: the checkpoint's env steps (track: nothing learned)
  if (algos::method(config.get<std::string>("method")).algorithm == "none") {
    track = std::make_unique<algos::TrackPolicy>();  // nothing learned: no checkpoint
  } else {
    actor = algos::make_run_actor(config.values(), demos);
    step = load_run_actor(run, config, *actor);
  }
  const auto evaluate = [&](double offset) {
    eval_options.start_offset = offset;
    auto results = track ? algos::evaluate(*track, *suite, demos, eval_options,
                                           config.get<int>("threads"), split)
                         : algos::evaluate(*actor, *suite, demos, eval_options,
                                           config.get<int>("threads"), split);
    if (results.empty())
      throw core::Error(run + "/demos.h5", "split", "no demos in split '" + split + "'");
    return results;
  };
  const std::string what =
      track ? std::string("nothing learned (method ") + config.get<std::string>("method") + ")"
            : "checkpoint at " + std::to_string(step) + " env steps";
  if (!r.count("offset-sweep")) {
    const auto results = evaluate(eval_options.start_offset);
    std::printf("%s: %s%s\n", run.c_str(), what.c_str(),
                eval_options.demo_shift != 0
                    ? (", each policy handed the demo " + std::to_string(eval_options.demo_shift) +
                       " places further along its split")
                          .c_str()
                    : "");
    nlohmann::json eval = algos::to_json(results, step);
    if (eval_options.start_offset > 0)
      for (const auto& [name, res] : results)
        std::printf("  %-9s starts offset by U(±%g) per axis: %d draws on a wall skipped\n",
                    name.c_str(), eval_options.start_offset, res.skipped_starts);
    print_eval(eval);
    if (r.count("out")) {
      eval["run"] = run;
      if (eval_options.demo_shift != 0) eval["demo_shift"] = eval_options.demo_shift;
      core::write_file_atomic(r["out"].as<std::string>(), eval.dump(2) + "\n");
      std::printf("wrote %s\n", r["out"].as<std::string>().c_str());
    }
    return 0;
  }
  // The sweep: one evaluation per offset, the same episodes (demos, obstacle seeds) in each.
  std::printf("%s: %s; success against start offset, %d episodes per split\n", run.c_str(),
              what.c_str(), eval_options.episodes);
  nlohmann::json rows = nlohmann::json::array();
  std::map<std::string, std::vector<double>> success;
  for (const double offset : sweep) {
    const auto results = evaluate(offset);
    nlohmann::json row = algos::to_json(results, step);
    row["start_offset"] = offset;
    rows.push_back(row);
    std::printf("  offset %5.2f:", offset);
    for (const auto& [name, res] : results) {
      success[name].push_back(res.success);
      std::printf("  %s %.3f ± %.3f (%d skipped)", name.c_str(), res.success, res.success_se(),
                  res.skipped_starts);
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  const nlohmann::json out = {
      {"run", run}, {"env_steps", step}, {"episodes", eval_options.episodes}, {"offsets", rows}};
  const std::string json_path =
      r.count("out") ? r["out"].as<std::string>() : run + "/offset_sweep.json";
  core::write_file_atomic(json_path, out.dump(2) + "\n");
  core::LinePlot plot(run + ": success against start offset (" + what + ")",
                      "start offset range R (uniform in [-R, R] per axis)", "success");
  size_t k = 0;
  for (const char* name : {"seen", "new_demo", "new_map"})
    if (success.count(name)) plot.add(name, sweep, success[name], core::series_color(k++));
  plot.set_y_range(0, 1);
  fs::create_directories(run + "/plots");
  plot.save(run + "/plots/offset_sweep.png");
  std::printf("wrote %s and %s/plots/offset_sweep.png\n", json_path.c_str(), run.c_str());
  return 0;
}

int command_export(const std::vector<std::string>& args) {
  cxxopts::Options options("itorl export",
                           "Write a trained run's policy (its actor, without replay, critics or "
                           "demos) to a folder of two files: policy.json and policy.pt.");
  options.add_options()("run", "run folder", cxxopts::value<std::string>())(
      "out", "the policy folder to create (absent or empty)", cxxopts::value<std::string>())(
      "h,help", "show this help");
  const auto r = parse_args(options, "export", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  if (!r.count("run")) throw core::Error("", "export", "missing --run (see itorl export --help)");
  if (!r.count("out")) throw core::Error("", "export", "missing --out (see itorl export --help)");
  const std::string run = r["run"].as<std::string>(), out = r["out"].as<std::string>();
  algos::export_policy(run, out);
  const auto bytes = fs::file_size(out + "/policy.pt");
  std::printf("%s: policy of %s (%.1f kB); control/pusher takes it as control.pusher_expert\n",
              out.c_str(), run.c_str(), static_cast<double>(bytes) / 1e3);
  return 0;
}

int render_run(const std::string& run, const std::string& split, int index, const std::string& out,
               const std::string& attention_out, const uint64_t* obstacle_seed, int size) {
  const core::Config config = load_config(run + "/config.json", {});
  torch::set_num_threads(config.get<int>("threads"));
  const std::string demo_file = run + "/demos.h5";
  const core::DemoSet demos = core::read_demo_file(demo_file);
  if (!split.empty()) {  // --demo counts within the split
    const std::string name = split == "seen" ? core::kSplitTrain : split;
    const auto in_split = demos.indices(name);
    if (index < 0 || index >= static_cast<int>(in_split.size()))
      throw core::Error(demo_file, "--demo",
                        "split '" + split + "' has " + std::to_string(in_split.size()) +
                            " demos, asked for number " + std::to_string(index));
    index = in_split[static_cast<size_t>(index)];
  }
  if (index < 0 || index >= static_cast<int>(demos.demos.size()))
    throw core::Error(
        demo_file, "--demo",
        "expected 0.." + std::to_string(demos.demos.size() - 1) + ", got " + std::to_string(index));
  const auto suite = envs::make_suite(demos.spec, demo_file);
  if (algos::method(config.get<std::string>("method")).algorithm == "none")
    throw core::Error(run, "method",
                      "'" + config.get<std::string>("method") +
                          "' has no networks to draw: `itorl render --demos " + run +
                          "/demos.h5` draws its demos, `itorl eval --run` its success");
  auto actor = algos::make_run_actor(config.values(), demos);
  load_run_actor(run, config, *actor);
  auto env = suite->make_env();
  const core::Demo& demo = demos.demos[static_cast<size_t>(index)];
  envs::Task task;
  task.info = demo.task;
  task.demo = &demo;
  const auto eval = config.at("eval").get<algos::EvalOptions>();
  core::MatrixRF obs = env->reset(task, obstacle_seed ? *obstacle_seed : eval.seed).transpose();
  algos::DemoPolicy policy(*actor, algos::action_bounds(suite->spec()));
  policy.set_demos({&demo});
  core::MatrixRF path;
  append_features(*env, path);
  std::vector<torch::Tensor> rows;
  envs::StepResult last;
  const bool want_attention = !attention_out.empty();
  do {
    torch::Tensor w;
    const core::MatrixRF a = policy.act(obs, true, want_attention ? &w : nullptr);
    if (want_attention) {
      if (!w.defined())
        throw core::Error(run, "actor.arch",
                          "architecture '" + config.get<std::string>("actor.arch") +
                              "' has no attention to draw (leave out --attention)");
      rows.push_back(w.squeeze(0).narrow(0, 0, demo.length()));
    }
    last = env->step(a.row(0).transpose());
    obs = last.observation.transpose();
    append_features(*env, path);
  } while (!last.terminated && !last.truncated);

  const std::string outcome =
      last.info.success ? "reached the goal" : (last.info.dead ? "crashed" : "timed out");
  save_picture(*suite, *env, demo, path,
               demos.spec.suite + "  demo " + std::to_string(index) + " (" +
                   algos::report_name(demo.task.split) + ")  agent " + outcome + " in " +
                   std::to_string(env->steps()) + " steps",
               size, out);
  const std::string summary = env->summary();
  std::printf("wrote %s: agent %s in %d steps%s\n", out.c_str(), outcome.c_str(), env->steps(),
              summary.empty() ? "" : (" (" + summary + ")").c_str());
  if (!attention_out.empty()) {
    // Paper Fig. 6(b): rows are agent steps, columns demo steps; the last layer, mean over heads.
    const torch::Tensor m = torch::stack(rows).contiguous();
    core::MatrixRF values(m.size(0), m.size(1));
    std::copy(m.data_ptr<float>(), m.data_ptr<float>() + m.numel(), values.data());
    const double W = 600, H = 600;
    core::Canvas c(static_cast<int>(W), static_cast<int>(H), {0, 0, W, H});
    c.clear();
    c.heatmap(values, {60, 40, W - 20, H - 40});
    c.text({60, H - 25}, "attention: agent steps (rows) x demo steps (columns)", 13);
    c.text({60, 15}, "demo step 0 .. " + std::to_string(values.cols() - 1), 12);
    c.text({5, H - 50}, "agent", 12);
    c.save(attention_out);
    std::printf("wrote %s (%lld x %lld)\n", attention_out.c_str(),
                static_cast<long long>(values.rows()), static_cast<long long>(values.cols()));
  }
  return 0;
}

int command_plot(const std::vector<std::string>& args) {
  cxxopts::Options options("itorl plot", "Draw a run's learning curves into <run>/plots/.");
  options.add_options()("run", "run folder", cxxopts::value<std::string>())("h,help",
                                                                            "show this help");
  const auto r = parse_args(options, "plot", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  if (!r.count("run")) throw core::Error("", "plot", "missing --run (see itorl plot --help)");
  const std::string run = r["run"].as<std::string>();
  const core::MetricsTable m = core::read_metrics_csv(run + "/metrics.csv");
  if (m.rows.empty())
    throw core::Error(run + "/metrics.csv", "", "no rows yet (the first evaluation writes one)");
  fs::create_directories(run + "/plots");
  const auto steps = m.column("env_steps");
  core::LinePlot success("success rate (deterministic policy; train: stochastic, random starts)",
                         "env steps", "success");
  size_t k = 0;
  const std::pair<const char*, const char*> curves[] = {{"success_seen", "seen"},
                                                        {"success_new_demo", "new_demo"},
                                                        {"success_new_map", "new_map"},
                                                        {"train_success", "train"}};
  for (const auto& [column, label] : curves) {
    const auto y = m.column(column);
    if (std::any_of(y.begin(), y.end(), [](double v) { return std::isfinite(v); }))
      success.add(label, steps, y, core::series_color(k));
    ++k;
  }
  success.set_y_range(0, 1);
  success.save(run + "/plots/success.png");
  auto has = [&](const char* column) {
    return std::find(m.columns.begin(), m.columns.end(), column) != m.columns.end();
  };
  // The statistics of the run's algorithm: SAC's losses and temperature, or BC's loss.
  std::string wrote = "success.png";
  core::LinePlot losses("losses", "env steps", "loss");
  k = 0;
  for (const auto& [column, label] : std::vector<std::pair<const char*, const char*>>{
           {"critic_loss", "critic"}, {"actor_loss", "actor"}, {"bc_loss", "behaviour cloning"}})
    if (has(column)) losses.add(label, steps, m.column(column), core::series_color(k++));
  if (k > 0) {
    losses.save(run + "/plots/losses.png");
    wrote += ", losses.png";
  }
  if (has("alpha") && has("entropy")) {
    core::LinePlot temperature("temperature and entropy", "env steps", "");
    temperature.add("alpha", steps, m.column("alpha"), core::series_color(2));
    temperature.add("entropy", steps, m.column("entropy"), core::series_color(3));
    temperature.save(run + "/plots/temperature.png");
    wrote += ", temperature.png";
  }
  std::printf("wrote %s/plots/: %s\n", run.c_str(), wrote.c_str());
  return 0;
}

}  // namespace itorl::tools
