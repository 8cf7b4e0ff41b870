// itorl eval and itorl export: a trained run evaluated on its splits, another demo file or a sweep
// of start offsets; its policy exported.

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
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
#include "core/json_text.h"
#include "core/line_plot.h"
#include "core/metrics.h"
#include "envs/registry.h"
#include "experiment/config_schema.h"
#include "experiment/episode_pictures.h"
#include "experiment/run_demos.h"
#include "experiment/run_policy.h"
#include "experiment/train_run.h"
#include "tools/commands.h"
#include "tools/rank_launcher.h"

namespace itorl::tools {
namespace fs = std::filesystem;
using namespace experiment;  // the run layer, which the command line parses and prints around

namespace {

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
      "length, how it ended (success, the env's failure word such as dead, time_limit, ended), "
      "its steps and return, how far along "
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
  const nlohmann::json written = core::read_json_file(out + "/policy.json");
  const bool pusher_expert = written.is_object() && written.value("method", "") == "sac" &&
                             written.contains("suite") &&
                             written["suite"].value("name", "") == "control/pusher";
  std::printf("%s: policy of %s (%.1f kB); itorl::Imitator loads it (docs/deploy.md)%s\n",
              out.c_str(), run.c_str(), static_cast<double>(bytes) / 1e3,
              pusher_expert ? "; control.pusher_expert takes it" : "");
  return 0;
}

}  // namespace itorl::tools
