// itorl train / eval: the torch side of the command line.

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <vector>

#include <cxxopts.hpp>

#include "tools/cli_args.h"

#include "algos/evaluator.h"
#include "algos/methods.h"
#include "algos/policy.h"
#include "algos/policy_file.h"
#include "algos/process_group.h"
#include "algos/run_networks.h"
#include "algos/trainer.h"
#include "core/atomic_file.h"
#include "core/canvas.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "core/file_lock.h"
#include "core/line_plot.h"
#include "core/metrics.h"
#include "core/progress.h"
#include "core/tfevents.h"
#include "envs/registry.h"
#include "experiment/config_schema.h"
#include "experiment/episode_pictures.h"
#include "experiment/picture.h"
#include "experiment/run_demos.h"
#include "experiment/run_policy.h"
#include "experiment/train_run.h"
#include "tools/commands.h"
#include "tools/rank_launcher.h"

namespace itorl::tools {
namespace fs = std::filesystem;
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

// itorl eval --episodes-out: one CSV row per episode (algos::EpisodeRecord), written whole.
void write_episodes_csv(const std::string& file, const std::vector<algos::EpisodeRecord>& records) {
  std::string text =
      "split,episode,demo,map_id,demo_steps,outcome,steps,return,reached,final_distance,"
      "other_end_distance\n";
  char row[256], other[32] = "";
  for (const auto& e : records) {
    if (std::isnan(e.other_end_distance))
      other[0] = '\0';  // no other training demo on its map: an empty cell
    else
      std::snprintf(other, sizeof other, "%.6g", e.other_end_distance);
    std::snprintf(row, sizeof row, "%s,%d,%d,%d,%d,%s,%d,%.6g,%.6g,%.6g,%s\n", e.split.c_str(),
                  e.episode, e.demo, e.map_id, e.demo_steps, e.outcome.c_str(), e.steps, e.ret,
                  e.reached, e.final_distance, other);
    text += row;
  }
  core::write_file_atomic(file, text);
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
      resume ? load_run_config(run_config, sets, plugins)
             : load_config(r.count("config") ? r["config"].as<std::string>() : "", sets, plugins);
  check_config(config);  // the suite, its domain section and the networks, before any output
  // Neither a config nor a preset, and the domain's default preset names no run size (the
  // built-in domains' "paper": the paper's networks and budget, hours). Say so rather than start
  // one unasked, and offer the domain's presets that are whole small runs.
  const bool preset_set = std::any_of(sets.begin(), sets.end(), [](const std::string& s) {
    return s.rfind("suite.preset=", 0) == 0;
  });
  const auto preset = config.get<std::string>("suite.preset");
  if (!resume && !r.count("config") && !preset_set && !run_size(preset)) {
    const auto suite = config.get<std::string>("suite.name");
    const auto& presets = envs::SuiteRegistry::global().domain_of(suite).presets;
    std::vector<std::string> offers;  // the smallest run first
    for (const auto& size : run_sizes())
      if (std::find(presets.begin(), presets.end(), size.preset) != presets.end())
        offers.push_back("--set suite.preset=" + size.preset + " (" + size.duration +
                         " on one core)");
    offers.push_back("--config FILE.json (benchmarks/configs/quickstart.json: 15 minutes)");
    offers.push_back("--set suite.preset=" + preset + " to run it anyway");
    std::string give;
    for (size_t i = 0; i < offers.size(); ++i)
      give += (i == 0 ? "" : i + 1 == offers.size() ? ", or " : ", ") + offers[i];
    throw core::Error("", "train",
                      "neither --config nor --set suite.preset: the defaults would train " +
                          config.get<std::string>("method") + " on " + suite + " at preset " +
                          preset + " (its networks and " +
                          std::to_string(config.get<int64_t>("train.env_steps")) +
                          " env steps: hours on one core). Give " + give);
  }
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

namespace {

// What each split of another demo file (eval --demos) is for a run: per split name, "seen"
// when every demo is one the run trained on, "new_demo" when none is but every map is one it
// trained on, "new_map" when no map is, else the counts ("mixed: 3 seen, 5 new_demo").
std::map<std::string, std::string> splits_for_run(const core::DemoSet& own,
                                                  const core::DemoSet& other) {
  std::set<uint64_t> maps;
  std::vector<const core::Demo*> trained;
  for (const int i : own.indices(core::kSplitTrain)) {
    const core::Demo& d = own.demos[static_cast<size_t>(i)];
    maps.insert(d.task.map_seed);
    trained.push_back(&d);
  }
  const auto same = [](const core::Demo& a, const core::Demo& b) {
    return a.task.map_seed == b.task.map_seed && a.length() == b.length() &&
           a.observations == b.observations && a.actions == b.actions;
  };
  std::map<std::string, std::string> out;
  for (const auto& split : core::split_names()) {
    const auto in = other.indices(split);
    if (in.empty()) continue;
    std::map<std::string, int> count;
    for (const int i : in) {
      const core::Demo& d = other.demos[static_cast<size_t>(i)];
      const bool seen = std::any_of(trained.begin(), trained.end(),
                                    [&](const core::Demo* t) { return same(*t, d); });
      ++count[seen ? "seen" : maps.count(d.task.map_seed) ? "new_demo" : "new_map"];
    }
    std::string label;
    if (count.size() == 1) {
      label = count.begin()->first;
    } else {
      label = "mixed:";
      for (const char* kind : {"seen", "new_demo", "new_map"})
        if (count.count(kind))
          label += (label.back() == ':' ? " " : ", ") + std::to_string(count[kind]) + " " + kind;
    }
    out[algos::report_name(split)] = label;
  }
  return out;
}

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
  // Each offset rounded to 12 significant digits: 6 × 0.4 is 2.4000000000000004 in binary,
  // and the sweep's JSON and plot should say 2.4, as the user wrote the step.
  for (int k = 0; k <= static_cast<int>(n); ++k) {
    char text12[32];
    std::snprintf(text12, sizeof text12, "%.12g", v[0] + k * v[2]);
    out.push_back(std::strtod(text12, nullptr));
  }
  return out;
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
      "best",
      "evaluate the run's best policy (best/, kept with train.keep_best) instead of its latest "
      "checkpoint")(
      "demos",
      "evaluate on this demo file's splits instead of the run's demos.h5 (demos it never saw: "
      "same domain and dimensions)",
      cxxopts::value<std::string>())(
      "demo-shift",
      "diagnostic: hand each episode's policy the demo K places further along its split (a "
      "policy that reads its demo fails; one that knows the task from the scene does not)",
      cxxopts::value<int>())(
      "episodes-out",
      "also write one CSV row per episode to this file: its split, demo, map, the demo's "
      "length, how it ended (success, dead, time_limit), its steps and return, how far along "
      "its demo it got (reached) and its last distance to the demo's end (docs/commands.md, eval)",
      cxxopts::value<std::string>())("h,help", "show this help");
  const auto r = parse_args(options, "eval", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  if (!r.count("run")) throw core::Error("", "eval", "missing --run (see itorl eval --help)");
  const std::string run = r["run"].as<std::string>();
  if (r.count("start-offset") && r.count("offset-sweep"))
    throw core::Error("", "--offset-sweep", "give --start-offset or --offset-sweep, not both");
  if (r.count("episodes-out") && r.count("offset-sweep"))
    throw core::Error("", "--episodes-out",
                      "records one evaluation's episodes: not with --offset-sweep (evaluate at "
                      "one --start-offset instead)");
  std::vector<std::string> sets;
  if (r.count("episodes"))
    sets.push_back("eval.episodes=" + std::to_string(r["episodes"].as<int>()));
  if (r.count("threads")) sets.push_back("threads=" + std::to_string(r["threads"].as<int>()));
  const core::Config config = load_run_or_policy_config(run, sets);
  // Before the demos are read: a run without best/ is refused at once.
  const std::string best = r.count("best") ? best_policy_folder(run, config) : std::string();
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
  // The actor is the run's (built for its own demos); the episodes are those of --demos if given.
  const core::DemoSet own = run_demo_set(run, config);
  const std::string demo_file = r.count("demos") ? r["demos"].as<std::string>() : run + "/demos.h5";
  const core::DemoSet demos = r.count("demos") ? demos_for_run(run, own, demo_file) : own;
  const auto suite = envs::make_suite(demos.spec, demo_file);
  std::unique_ptr<algos::EvalPolicy> track;
  std::shared_ptr<models::Actor> actor;
  int64_t step = 0;  // what was evaluated: the checkpoint's env steps (track: nothing learned)
  std::string source;
  if (algos::method(config.get<std::string>("method")).algorithm == "none") {
    // Nothing learned: no checkpoint.
    track = std::make_unique<algos::TrackPolicy>(config.at("track").get<algos::TrackOptions>());
  } else {
    if (best.empty()) {
      TrainedActor trained = load_trained_actor(run, config, own);
      actor = trained.actor;
      step = trained.env_steps;
      source = trained.source;
    } else {
      const algos::LoadedPolicy kept = algos::load_policy(best);  // a policy folder
      actor = kept.actor;
      step = kept.env_steps;
      source = "best policy (best/), from " + std::to_string(step) + " env steps";
    }
  }
  const auto evaluate = [&](double offset) {
    eval_options.start_offset = offset;
    auto results =
        track ? algos::evaluate(*track, *suite, demos, eval_options, config.get<int>("threads"),
                                split)
              : algos::evaluate(*actor, algos::policy_bounds(suite->spec(), config.values()),
                                *suite, demos, eval_options, config.get<int>("threads"), split);
    if (results.empty()) throw core::Error(demo_file, "split", "no demos in split '" + split + "'");
    return results;
  };
  const std::string what =
      (track ? std::string("nothing learned (method ") + config.get<std::string>("method") + ")"
             : source) +
      (r.count("demos") ? ", on the demos of " + demo_file : std::string());
  // Another file's splits are named as that file names them; say what they are for this run
  // (a file of another seed: its "seen" demos are new ones here).
  std::map<std::string, std::string> for_run;
  if (r.count("demos")) {
    for_run = splits_for_run(own, demos);
    for (const auto& [name, label] : for_run)
      if (label != name)
        std::printf("note: %s's %s demos are, for this run, %s (rows keep the file's names)\n",
                    demo_file.c_str(), name.c_str(), label.c_str());
  }
  if (!r.count("offset-sweep")) {
    std::vector<algos::EpisodeRecord> records;
    if (r.count("episodes-out")) eval_options.records = &records;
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
    print_evaluation(eval);
    if (r.count("out")) {
      eval["run"] = run;
      eval["demos"] = demo_file;
      if (!for_run.empty()) eval["splits_for_run"] = for_run;
      if (eval_options.demo_shift != 0) eval["demo_shift"] = eval_options.demo_shift;
      core::write_file_atomic(r["out"].as<std::string>(), eval.dump(2) + "\n");
      std::printf("wrote %s\n", r["out"].as<std::string>().c_str());
    }
    if (r.count("episodes-out")) {
      write_episodes_csv(r["episodes-out"].as<std::string>(), records);
      std::printf("wrote %s (%zu episodes)\n", r["episodes-out"].as<std::string>().c_str(),
                  records.size());
    }
    return 0;
  }
  // The sweep: one evaluation per offset, the same episodes (demos, obstacle seeds) in each.
  std::printf("%s: %s; success against start offset, %d episodes per split\n", run.c_str(),
              what.c_str(), eval_options.episodes);
  nlohmann::json rows = nlohmann::json::array();
  std::map<std::string, std::vector<double>> success, success_se;
  for (const double offset : sweep) {
    const auto results = evaluate(offset);
    nlohmann::json row = algos::to_json(results, step);
    row["start_offset"] = offset;
    rows.push_back(row);
    std::printf("  offset %5.2f:", offset);
    for (const auto& [name, res] : results) {
      success[name].push_back(res.success);
      success_se[name].push_back(res.success_se());
      std::printf("  %s %.3f ± %.3f (%d skipped)", name.c_str(), res.success, res.success_se(),
                  res.skipped_starts);
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  const nlohmann::json out = {{"run", run},
                              {"demos", demo_file},
                              {"env_steps", step},
                              {"episodes", eval_options.episodes},
                              {"offsets", rows}};
  const std::string json_path =
      r.count("out") ? r["out"].as<std::string>() : run + "/offset_sweep.json";
  core::write_file_atomic(json_path, out.dump(2) + "\n");
  core::LinePlot plot(run + ": success against start offset (" + what + ")",
                      "start offset range R (uniform in [-R, R] per axis)", "success");
  size_t k = 0;
  for (const char* name : {"seen", "new_demo", "new_map"})
    if (success.count(name))
      plot.add(name + std::string(" (± standard error)"), sweep, success[name],
               core::series_color(k++), success_se[name]);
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
  // Only a `sac` policy of control/pusher can be Pusher's expert: say so to that one alone.
  std::ifstream in(out + "/policy.json");
  const nlohmann::json written = nlohmann::json::parse(in, nullptr, false);
  const bool pusher_expert = written.is_object() && written.value("method", "") == "sac" &&
                             written.contains("suite") &&
                             written["suite"].value("name", "") == "control/pusher";
  std::printf("%s: policy of %s (%.1f kB); itorl::Imitator loads it (docs/deploy.md)%s\n",
              out.c_str(), run.c_str(), static_cast<double>(bytes) / 1e3,
              pusher_expert ? "; control.pusher_expert takes it" : "");
  return 0;
}

int render_run(const std::string& run, const std::string& split, int index, const std::string& out,
               const std::string& attention_out, const uint64_t* obstacle_seed, int size,
               const std::string& other_demos) {
  const core::Config config = load_run_or_policy_config(run, {});
  torch::set_num_threads(config.get<int>("threads"));
  if (algos::method(config.get<std::string>("method")).algorithm == "none")
    throw core::Error(run, "method",
                      "'" + config.get<std::string>("method") +
                          "' has no networks to draw: `itorl render --demos " + run +
                          "/demos.h5` draws its demos, `itorl eval --run` its success");
  // The actor is the run's; the demo drawn is of --demos if given.
  const core::DemoSet own = run_demo_set(run, config);
  const std::string demo_file = other_demos.empty() ? run + "/demos.h5" : other_demos;
  const core::DemoSet demos = other_demos.empty() ? own : demos_for_run(run, own, other_demos);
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
  const std::shared_ptr<models::Actor> actor = load_trained_actor(run, config, own).actor;
  auto env = suite->make_env();
  const core::Demo& demo = demos.demos[static_cast<size_t>(index)];
  const auto in_split = demos.indices(demo.task.split);
  const auto place =
      static_cast<size_t>(std::find(in_split.begin(), in_split.end(), index) - in_split.begin());
  const std::string demo_name = algos::report_name(demo.task.split) + " demo " +
                                std::to_string(place) + " (file index " + std::to_string(index) +
                                ")";
  // By default the world of this demo's episode in `itorl eval` (obstacles from eval.seed + j
  // for its episode j within the split), or eval.seed + its place in the split if the
  // evaluation's even spread skips it.
  const auto eval = config.at("eval").get<algos::EvalOptions>();
  uint64_t seed = 0;
  std::string seed_note;
  std::vector<double> start;  // the demo's, unless itorl eval moved it (eval.start_offset)
  if (obstacle_seed) {
    seed = *obstacle_seed;
  } else {
    const std::vector<int> places =
        algos::spread_evenly(static_cast<int>(in_split.size()), eval.episodes);
    const auto at = std::find(places.begin(), places.end(), static_cast<int>(place));
    const bool evaluated = at != places.end();
    const size_t episode = evaluated ? static_cast<size_t>(at - places.begin()) : place;
    seed = eval.seed + episode;
    seed_note = evaluated ? "the world and start of its episode " + std::to_string(episode) +
                                " in itorl eval"
                          : "not among itorl eval's episodes";
    if (evaluated) start = algos::episode_start(*env, demo, eval, episode);
  }
  const std::string prefix = fs::path(run).lexically_normal().filename().string() + ": " +
                             config.get<std::string>("method") + " on " + demos.spec.suite + ", " +
                             demo_name;
  const EpisodeDrawing drawn =
      draw_episode(*actor, algos::policy_bounds(suite->spec(), config.values()), *suite, demo, seed,
                   prefix, demos.spec.suite + ", " + demo_name, size, out, attention_out,
                   "architecture '" + config.get<std::string>("actor.arch") + "' of " + run, start);
  std::printf("wrote %s: agent %s in %d steps%s (episode seed %llu%s)\n", out.c_str(),
              drawn.outcome.c_str(), drawn.steps,
              drawn.summary.empty() ? "" : (", " + drawn.summary).c_str(),
              static_cast<unsigned long long>(seed),
              seed_note.empty() ? "" : (": " + seed_note).c_str());
  if (drawn.attention)
    std::printf("wrote %s (%lld x %lld)\n", attention_out.c_str(),
                static_cast<long long>(drawn.attention_rows),
                static_cast<long long>(drawn.attention_cols));
  return 0;
}

int render_run_grid(const std::string& run, const std::string& split, int count,
                    const std::string& out, int size) {
  if (count < 1 || count > 64) throw core::Error("", "--grid", "expected 1..64 episodes");
  const core::Config config = load_run_or_policy_config(run, {});
  torch::set_num_threads(config.get<int>("threads"));
  if (algos::method(config.get<std::string>("method")).algorithm == "none")
    throw core::Error(run, "method",
                      "'" + config.get<std::string>("method") +
                          "' has no networks to draw: `itorl eval --run` gives its success");
  const core::DemoSet demos = run_demo_set(run, config);
  const std::string name = split.empty() || split == "seen" ? core::kSplitTrain : split;
  const auto in_split = demos.indices(name);
  if (in_split.empty())
    throw core::Error(run + "/demos.h5", "--split", "the run has no " + split + " demos");
  const auto suite = envs::make_suite(demos.spec, run + "/demos.h5");
  const std::shared_ptr<models::Actor> actor = load_trained_actor(run, config, demos).actor;
  const auto eval = config.at("eval").get<algos::EvalOptions>();
  const auto bounds = algos::policy_bounds(suite->spec(), config.values());
  // Episodes of itorl eval (their demos, worlds and starts), spread over the evaluation.
  int evaluated = 0;
  const std::vector<EvalEpisode> shown =
      shown_eval_episodes(demos, name, eval.episodes, count, &evaluated);
  const std::string report = algos::report_name(name);
  const core::ScratchFolder scratch(out, "grid");
  std::vector<std::string> panels, captions;
  std::vector<core::Color> colors;
  int reached = 0;
  for (const EvalEpisode& e : shown) {
    const std::string panel = scratch.file("panel" + std::to_string(panels.size()) + ".png");
    const std::string label = report + " demo " + std::to_string(e.place);
    const EpisodeDrawing drawn = draw_eval_episode(*actor, bounds, *suite, *e.demo, eval, e.episode,
                                                   label, label, size, panel);
    reached += drawn.success;
    panels.push_back(panel);
    captions.push_back(label + " (episode " + std::to_string(e.episode) + "): " + drawn.outcome +
                       " in " + std::to_string(drawn.steps) + " steps");
    colors.push_back(drawn.success ? core::Color{0.05, 0.5, 0.15, 1} : core::colors::kRed);
  }
  const int n = static_cast<int>(shown.size());
  const std::string title = fs::path(run).lexically_normal().filename().string() + ": " +
                            config.get<std::string>("method") + " on " + demos.spec.suite + ", " +
                            report + ": " + std::to_string(reached) + " of " + std::to_string(n) +
                            " episodes reached the goal (" + std::to_string(n) +
                            " of itorl eval's " + std::to_string(evaluated) + ", spread evenly)";
  const int columns = n <= 4 ? n : (n <= 9 ? 3 : 4);
  save_grid(panels, captions, colors, columns, title, out);
  std::printf("wrote %s: %d of %d %s episodes reached the goal (episodes", out.c_str(), reached, n,
              report.c_str());
  for (const EvalEpisode& e : shown) std::printf(" %d", e.episode);
  std::printf(" of itorl eval's %d)\n", evaluated);
  return 0;
}

namespace {

// "<run folder's name>: <method> on <suite>" as the run's config.json says (the folder's name
// alone without one), for the pictures' titles.
std::string run_title(const std::string& run) {
  fs::path name = fs::path(run).lexically_normal();
  if (name.filename().empty()) name = name.parent_path();  // "runs/x/"
  std::string title = name.filename().string();
  std::ifstream in(run + "/config.json");
  if (!in) return title;
  try {
    const nlohmann::json c = nlohmann::json::parse(in);
    title += ": " + c.at("method").get<std::string>() + " on " +
             c.at("suite").at("name").get<std::string>();
  } catch (const nlohmann::json::exception&) {
    // a damaged config: the title goes without it (plotting needs only metrics.csv)
  }
  return title;
}

core::MetricsTable read_run_metrics(const std::string& run) {
  const core::MetricsTable m = core::read_metrics_csv(run + "/metrics.csv");
  if (m.rows.empty())
    throw core::Error(run + "/metrics.csv", "", "no rows yet (the first evaluation writes one)");
  return m;
}

// Several runs on one picture per split (and per loss): one curve each, named by its folder
// below the runs' common parent.
int plot_runs(const std::vector<std::string>& runs, std::string out) {
  std::vector<core::MetricsTable> tables;
  for (const auto& run : runs) tables.push_back(read_run_metrics(run));
  std::vector<fs::path> paths;
  for (const auto& run : runs) paths.push_back(fs::absolute(run).lexically_normal());
  fs::path common = paths.front().parent_path();
  for (const auto& p : paths)
    while (!common.empty() && p.string().rfind(common.string() + "/", 0) != 0 &&
           common != common.root_path())
      common = common.parent_path();
  std::vector<std::string> labels;
  for (const auto& p : paths) labels.push_back(p.lexically_relative(common).string());
  if (out.empty()) out = (common / "plots").string();
  fs::create_directories(out);
  std::string wrote;
  const std::pair<const char*, const char*> panels[] = {
      {"success_seen", "success on seen demos"},
      {"success_new_demo", "success on new demos"},
      {"success_new_map", "success on new maps"},
      {"train_success", "training success (stochastic, random starts)"},
      {"critic_loss", "critic loss"},
      {"actor_loss", "actor loss"},
      {"bc_loss", "behaviour cloning loss"}};
  for (const auto& [column, title] : panels) {
    core::LinePlot plot(std::string(title) + ": " + std::to_string(runs.size()) + " runs",
                        "env steps", column);
    size_t drawn = 0;
    for (size_t i = 0; i < tables.size(); ++i) {
      const auto& m = tables[i];
      if (std::find(m.columns.begin(), m.columns.end(), column) == m.columns.end()) continue;
      const auto y = m.column(column);
      if (std::none_of(y.begin(), y.end(), [](double v) { return std::isfinite(v); })) continue;
      plot.add(labels[i], m.column("env_steps"), y, core::series_color(i));
      ++drawn;
    }
    if (drawn == 0) continue;
    if (std::string(column).find("success") != std::string::npos) plot.set_y_range(0, 1);
    plot.save(out + "/" + column + ".png");
    wrote += (wrote.empty() ? "" : ", ") + std::string(column) + ".png";
  }
  std::printf("wrote %s/: %s (%zu runs)\n", out.c_str(), wrote.c_str(), runs.size());
  return 0;
}

}  // namespace

int command_plot(const std::vector<std::string>& args) {
  cxxopts::Options options("itorl plot",
                           "Draw a run's learning curves into <run>/plots/, or several runs' "
                           "side by side (one picture per split and loss).");
  options.add_options()("run", "run folder (repeatable: several runs on the same pictures)",
                        cxxopts::value<std::vector<std::string>>())(
      "out", "folder for the pictures (default: <run>/plots, or the runs' common parent's plots/)",
      cxxopts::value<std::string>())("h,help", "show this help");
  const auto r = parse_args(options, "plot", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  if (!r.count("run")) throw core::Error("", "plot", "missing --run (see itorl plot --help)");
  const auto runs = r["run"].as<std::vector<std::string>>();
  const std::string out_dir = r.count("out") ? r["out"].as<std::string>() : "";
  if (runs.size() > 1) return plot_runs(runs, out_dir);
  const std::string run = runs.front();
  const std::string plots = out_dir.empty() ? run + "/plots" : out_dir;
  const core::MetricsTable m = read_run_metrics(run);
  fs::create_directories(plots);
  const auto steps = m.column("env_steps");
  const std::string title = run_title(run);
  core::LinePlot success(title + ": success per split", "env steps", "success");
  size_t k = 0;
  const std::pair<const char*, const char*> curves[] = {{"success_seen", "seen"},
                                                        {"success_new_demo", "new_demo"},
                                                        {"success_new_map", "new_map"},
                                                        {"train_success", "train (stoch.)"}};
  for (const auto& [column, label] : curves) {
    const auto y = m.column(column);
    if (std::any_of(y.begin(), y.end(), [](double v) { return std::isfinite(v); }))
      success.add(label, steps, y, core::series_color(k));
    ++k;
  }
  success.set_y_range(0, 1);
  success.save(plots + "/success.png");
  auto has = [&](const char* column) {
    return std::find(m.columns.begin(), m.columns.end(), column) != m.columns.end();
  };
  // The statistics of the run's algorithm: SAC's losses and temperature, or BC's loss.
  std::string wrote = "success.png";
  // One panel per loss: a critic's (about 1000) and an actor's (about 10) on one axis would
  // flatten the smaller.
  std::vector<core::LinePlot> losses;
  k = 0;
  for (const auto& [column, label] :
       std::vector<std::pair<const char*, const char*>>{{"critic_loss", "critic loss"},
                                                        {"actor_loss", "actor loss"},
                                                        {"bc_loss", "behaviour cloning loss"}}) {
    if (!has(column)) continue;
    const auto y = m.column(column);
    if (std::none_of(y.begin(), y.end(), [](double v) { return std::isfinite(v); })) continue;
    losses.emplace_back(title + ": " + label, "env steps", "");
    losses.back().add(label, steps, y, core::series_color(k++));
  }
  if (!losses.empty()) {
    std::vector<const core::LinePlot*> panels;
    for (const auto& p : losses) panels.push_back(&p);
    core::save_panels(panels, plots + "/losses.png");
    wrote += ", losses.png";
  }
  if (has("alpha") && has("entropy")) {  // apart too: α falls to 0.01 while entropy is -2..2
    core::LinePlot alpha(title + ": temperature alpha", "env steps", "");
    alpha.add("alpha", steps, m.column("alpha"), core::series_color(2));
    core::LinePlot entropy(title + ": policy entropy", "env steps", "");
    entropy.add("entropy", steps, m.column("entropy"), core::series_color(3));
    core::save_panels({&alpha, &entropy}, plots + "/temperature.png");
    wrote += ", temperature.png";
  }
  std::printf("wrote %s/: %s\n", plots.c_str(), wrote.c_str());
  return 0;
}

}  // namespace itorl::tools
