#include "tools/commands.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <numeric>

#include <cxxopts.hpp>

#include "tools/cli_args.h"

#include "algos/methods.h"
#include "algos/run_networks.h"
#include "core/atomic_file.h"
#include "core/canvas.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "core/progress.h"
#include "envs/conformance.h"
#include "envs/registry.h"
#include "experiment/config_schema.h"
#include "experiment/picture.h"
#include "experiment/plugins.h"
#include "experiment/run_demos.h"
#include "models/registry.h"

namespace itorl::tools {
using namespace experiment;  // the run layer, which the command line parses and prints around
namespace {

template <class T>
T required(const cxxopts::ParseResult& r, const std::string& name, const std::string& command) {
  if (!r.count(name))
    throw core::Error("", command, "missing --" + name + " (see itorl " + command + " --help)");
  return r[name].as<T>();
}

struct Lengths {
  int count = 0, min = 0, max = 0;
  double mean = 0;
};

Lengths lengths(const core::DemoSet& set, const std::vector<int>& indices) {
  Lengths l;
  l.count = static_cast<int>(indices.size());
  if (indices.empty()) return l;
  l.min = INT32_MAX;
  for (int i : indices) {
    const int T = set.demos[static_cast<size_t>(i)].length();
    l.min = std::min(l.min, T);
    l.max = std::max(l.max, T);
    l.mean += T;
  }
  l.mean /= l.count;
  return l;
}

void print_summary(const core::DemoSet& set, const std::string& source) {
  const auto& s = set.spec;
  int maps = 0;
  for (const auto& d : set.demos) maps = std::max(maps, d.task.map_id + 1);
  std::printf("%s\n  suite            %s\n", source.c_str(), s.suite.c_str());
  std::printf("  observation_dim  %d\n  action_dim       %d\n  feature_dim      %d (",
              s.observation_dim, s.action_dim, s.feature_dim);
  for (size_t i = 0; i < s.feature_names.size(); ++i)
    std::printf("%s%s", i ? ", " : "", s.feature_names[i].c_str());
  std::printf(")\n  task_param_dim   %d\n  maps             %d\n  demos            %zu\n",
              s.task_param_dim, maps, set.demos.size());
  if (s.provenance.contains("suite") && s.provenance["suite"].is_object()) {
    // How to make the same file again: the seed, the preset and the sizes it was made with.
    const auto& suite = s.provenance["suite"];
    std::string command = "itorl demos --suite " + s.suite;
    if (const auto preset = suite.value("preset", std::string()); !preset.empty())
      command += " --preset " + preset;
    if (s.provenance.contains("seed")) command += " --set seed=" + s.provenance["seed"].dump();
    for (const auto& [key, value] : suite.items())  // the sizes
      if (key != "name" && key != "preset") command += " --set suite." + key + "=" + value.dump();
    command += " --out FILE.h5";
    std::printf("  made by          %s\n", command.c_str());
    if (s.env_options.is_object() && !s.env_options.empty())
      std::printf("                   with the env options the file records (env_options: %s)\n",
                  s.env_options.dump().c_str());
  } else {
    std::printf("  made by          not recorded (made elsewhere, or before itorl recorded it)\n");
  }
  std::printf("  %-13s %6s %6s %6s %8s\n", "split", "demos", "min T", "max T", "mean T");
  for (const auto& split : core::split_names()) {
    const Lengths l = lengths(set, set.indices(split));
    if (l.count == 0) continue;
    // The file's split "train" is what evaluations report as "seen".
    const std::string label = split == core::kSplitTrain ? split + " (seen)" : split;
    std::printf("  %-13s %6d %6d %6d %8.1f\n", label.c_str(), l.count, l.min, l.max, l.mean);
  }
}

// What the networks' input normaliser makes of the train split (algos::model_spec): each
// observation dimension's mean and std, and where each std floor (normalize.*) binds.
void print_normalisation(const core::DemoSet& set) {
  if (set.indices(core::kSplitTrain).empty()) return;
  const models::ModelSpec raw = algos::model_spec(set, algos::NormalizeOptions{1e-30, false});
  const models::ModelSpec absolute = algos::model_spec(set, algos::NormalizeOptions{});
  const models::ModelSpec relative = algos::model_spec(set, algos::NormalizeOptions{0.1, true});
  std::printf(
      "  observations on the train split (the networks' inputs: (s - mean) / max(std, "
      "floor)); a: normalize.std_floor 0.1 binds, r: with normalize.relative it binds\n");
  std::printf("  %-5s %11s %11s\n", "dim", "mean", "std");
  for (size_t c = 0; c < raw.observation_std.size(); ++c)
    std::printf("  s[%zu]%s %11.4g %11.4g %s%s\n", c, c < 10 ? " " : "", raw.observation_mean[c],
                raw.observation_std[c],
                absolute.observation_std[c] > raw.observation_std[c] ? "a" : " ",
                relative.observation_std[c] > raw.observation_std[c] ? "r" : " ");
}

std::vector<std::string> plugin_paths(const cxxopts::ParseResult& r) {
  return r.count("plugin") ? r["plugin"].as<std::vector<std::string>>()
                           : std::vector<std::string>{};
}

void load_plugins(const cxxopts::ParseResult& r) {
  for (const auto& p : plugin_paths(r)) load_plugin(p);
}

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// Every registered suite, domain by domain.
void print_suites() {
  for (const envs::Domain& d : envs::SuiteRegistry::global().domains()) {
    std::printf("domain %s: %s\n  presets: %s; config section \"%s\"\n", d.name.c_str(),
                d.description.c_str(), joined(d.presets).c_str(), d.name.c_str());
    for (const envs::SuiteEntry& e : d.suites)
      std::printf("  %-26s %s (splits: %s)\n", e.name.c_str(), e.description.c_str(),
                  joined(e.splits).c_str());
  }
}

}  // namespace

int command_demos(const std::vector<std::string>& args) {
  cxxopts::Options options("itorl demos", "Generate the expert demonstrations of a task suite.");
  options.add_options()("suite", "suite name, e.g. maze/single/obs/coord",
                        cxxopts::value<std::string>())("out", "output demo file (HDF5)",
                                                       cxxopts::value<std::string>())(
      "preset", "one of the suite's presets (maze: paper, medium, small or tiny; itorl demos --list)",
      cxxopts::value<std::string>())("config", "JSON config file", cxxopts::value<std::string>())(
      "set", "override a config key: key=value (repeatable)",
      cxxopts::value<std::vector<std::string>>())(
      "plugin", "load domains or architectures from this shared library (repeatable)",
      cxxopts::value<std::vector<std::string>>())("list", "list the registered suites")(
      "h,help", "show this help");
  const auto r = parse_args(options, "demos", args);
  load_plugins(r);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    print_suites();
    return 0;
  }
  if (r.count("list")) {
    print_suites();
    return 0;
  }
  const auto out = required<std::string>(r, "out", "demos");
  std::vector<std::string> sets;
  if (r.count("suite")) sets.push_back("suite.name=" + r["suite"].as<std::string>());
  if (r.count("preset")) sets.push_back("suite.preset=" + r["preset"].as<std::string>());
  if (r.count("set"))
    for (const auto& s : r["set"].as<std::vector<std::string>>()) sets.push_back(s);
  const core::Config config =
      load_config(r.count("config") ? r["config"].as<std::string>() : "", sets, plugin_paths(r));
  const auto suite_options = config.at("suite").get<envs::SuiteOptions>();
  const auto suite = envs::make_suite(config.values());
  core::AtomicFile check(out);  // fail on an unwritable output before generating anything
  (void)check;

  const int total =
      (suite_options.maps * (suite_options.train_demos_per_map + suite_options.new_demos_per_map)) +
      suite_options.new_maps * suite_options.new_map_demos;
  core::Progress progress("demos " + suite->name(), total, "demos");
  core::DemoSet set = suite->generate(config.get<uint64_t>("seed"), &progress);
  progress.finish();
  record_provenance(set, config);
  write_demo_file(out, set);
  for (const std::string& note : set.notes) std::printf("%s\n", note.c_str());
  print_summary(set, out);
  return 0;
}

int command_info(const std::vector<std::string>& args) {
  cxxopts::Options options("itorl info",
                           "Summarise a demo file; without one, list what is registered (domains "
                           "and their suites, methods, architectures).");
  options.add_options()("file", "demo file", cxxopts::value<std::string>())(
      "plugin", "load domains or architectures from this shared library first (repeatable)",
      cxxopts::value<std::vector<std::string>>())("h,help", "show this help");
  options.parse_positional({"file"});
  options.positional_help("[FILE]");
  const auto r = parse_args(options, "info", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  load_plugins(r);
  if (r.count("file")) {
    const auto file = r["file"].as<std::string>();
    const core::DemoSet set = core::read_demo_file(file);
    print_summary(set, file);
    print_normalisation(set);
    return 0;
  }
  print_suites();
  const auto& models = models::Registry::global();
  std::vector<std::string> method_names;
  for (const auto& m : algos::methods()) method_names.push_back(m.name);
  std::printf("methods:              %s\n", joined(method_names).c_str());
  std::printf("actor architectures:  %s\ncritic architectures: %s\n",
              joined(models.actor_names()).c_str(), joined(models.critic_names()).c_str());
  // The presets that size a whole run, and the train and eval keys each sets (the networks:
  // each architecture's own size of that name).
  for (const auto& size : run_sizes()) {
    std::string keys;
    for (const auto& [section, values] : size.overlay.items())
      for (const auto& [key, value] : values.items())
        keys += (keys.empty() ? "" : ", ") + section + "." + key + " " + value.dump();
    std::printf("run size %-6s %s on one core: %s, the architectures' %s networks\n",
                size.preset.c_str(), size.duration.c_str(), keys.c_str(), size.preset.c_str());
  }
  return 0;
}

int command_render(const std::vector<std::string>& args) {
  cxxopts::Options options(
      "itorl render",
      "Draw a demo as its suite draws it (the maze: walls black, obstacles brown, demo states "
      "gray, start blue, goal green, agent path red).");
  options.add_options()("demos", "demo file", cxxopts::value<std::string>())(
      "run", "a trained run: draw its agent on --demo N", cxxopts::value<std::string>())(
      "demo",
      "with --run: demo index in the run's demos.h5, or in --demos (within --split if given)",
      cxxopts::value<int>()->default_value("0"))("split", "with --run: seen, new_demo or new_map",
                                                 cxxopts::value<std::string>())(
      "attention", "with --run: also draw the attention map (agent steps x demo steps) here",
      cxxopts::value<std::string>())(
      "grid",
      "with --run: N of itorl eval's episodes on --split (default new_demo) spread evenly over "
      "the evaluation, in one picture with each one's outcome",
      cxxopts::value<int>())("index", "episode index in the file",
                             cxxopts::value<int>()->default_value("0"))(
      "out", "output picture (.png or .svg)", cxxopts::value<std::string>())(
      "obstacles",
      "draw the episode with this seed, the world changed as in training (maze: its obstacles)",
      cxxopts::value<uint64_t>())(
      "replay", "replay the demo's actions in that episode and draw the path (red)")(
      "size", "picture width in pixels", cxxopts::value<int>()->default_value("640"))(
      "plugin", "load domains from this shared library first (repeatable)",
      cxxopts::value<std::vector<std::string>>())("h,help", "show this help");
  const auto r = parse_args(options, "render", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  load_plugins(r);
  if (r.count("run") && r.count("grid")) {
    for (const char* other : {"demo", "index", "attention", "obstacles", "demos", "replay"})
      if (r.count(other))
        throw core::Error(
            "", std::string("--") + other,
            "--grid draws itorl eval's own episodes: leave out --" + std::string(other));
    return render_run_grid(r["run"].as<std::string>(),
                           r.count("split") ? r["split"].as<std::string>() : "new_demo",
                           r["grid"].as<int>(), required<std::string>(r, "out", "render"),
                           r.count("size") ? r["size"].as<int>() : 320);
  }
  if (r.count("grid"))
    throw core::Error("", "--grid", "draws a trained run's episodes: give --run");
  if (r.count("run")) {
    const auto out = required<std::string>(r, "out", "render");
    const uint64_t seed = r.count("obstacles") ? r["obstacles"].as<uint64_t>() : 0;
    // With --demos, the demo is --demo N (within --split) or --index N of that file.
    if (r.count("index") && r.count("demo"))
      throw core::Error("", "--index", "give --demo N (within --split) or --index N, not both");
    if (r.count("index") && r.count("split"))
      throw core::Error("", "--index", "counts over the whole file: use --demo N with --split");
    const int demo = r.count("index") ? r["index"].as<int>() : r["demo"].as<int>();
    return render_run(r["run"].as<std::string>(),
                      r.count("split") ? r["split"].as<std::string>() : "", demo, out,
                      r.count("attention") ? r["attention"].as<std::string>() : "",
                      r.count("obstacles") ? &seed : nullptr, r["size"].as<int>(),
                      r.count("demos") ? r["demos"].as<std::string>() : "");
  }
  const auto file = required<std::string>(r, "demos", "render");
  const auto out = required<std::string>(r, "out", "render");
  const int index = r["index"].as<int>();
  const int size = r["size"].as<int>();
  if (size < 64 || size > 8192) throw core::Error("", "--size", "expected 64..8192 pixels");
  const core::DemoSet set = core::read_demo_file(file);
  if (index < 0 || index >= static_cast<int>(set.demos.size()))
    throw core::Error(
        file, "--index",
        "expected 0.." + std::to_string(set.demos.size() - 1) + ", got " + std::to_string(index));
  const core::Demo& demo = set.demos[static_cast<size_t>(index)];
  const auto suite = envs::make_suite(set.spec, file);
  auto env = suite->make_env();

  envs::Task task;
  task.info = demo.task;
  task.demo = r.count("obstacles") ? &demo : nullptr;
  env->reset(task, r.count("obstacles") ? r["obstacles"].as<uint64_t>() : 0);

  core::MatrixRF path;
  append_features(*env, path);
  bool replay_success = false;
  if (r.count("replay")) {
    for (int t = 0; t < demo.length(); ++t) {
      const auto step = env->step(demo.actions.row(t).transpose());
      append_features(*env, path);
      if (step.terminated || step.truncated) {
        replay_success = step.info.success;
        break;
      }
    }
  }
  std::string title = set.spec.suite + "  episode " + std::to_string(index) + " (" +
                      demo.task.split + ", map " + std::to_string(demo.task.map_id) + ", T " +
                      std::to_string(demo.length()) + ")";
  if (r.count("replay")) title += replay_success ? "  replay: reached goal" : "  replay: failed";
  save_picture(*suite, *env, demo, path, title, size, out);
  const std::string summary = env->summary();
  std::printf("wrote %s%s\n", out.c_str(), summary.empty() ? "" : (" (" + summary + ")").c_str());
  return 0;
}

int command_check(const std::vector<std::string>& args) {
  cxxopts::Options options("itorl check",
                           "Check that suites keep the env contract (envs/env.h): dimensions, "
                           "determinism, exact replay, clipping, errors, demo states, drawing.");
  options.add_options()("suite", "only this suite (default: every registered suite)",
                        cxxopts::value<std::vector<std::string>>())(
      "preset", "sizes to generate demos at (default: tiny, else the domain's last preset)",
      cxxopts::value<std::string>())("seed", "seed of the demos and random actions",
                                     cxxopts::value<uint64_t>()->default_value("1"))(
      "picture", "save each suite's drawing here (a folder)", cxxopts::value<std::string>())(
      "plugin", "load domains from this shared library first (repeatable)",
      cxxopts::value<std::vector<std::string>>())("h,help", "show this help");
  const auto r = parse_args(options, "check", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  load_plugins(r);
  const auto& registry = envs::SuiteRegistry::global();
  const std::vector<std::string> names =
      r.count("suite") ? r["suite"].as<std::vector<std::string>>() : registry.suite_names();
  const uint64_t seed = r["seed"].as<uint64_t>();
  int failed = 0;
  for (const auto& name : names) {
    const std::string preset = r.count("preset")
                                   ? r["preset"].as<std::string>()
                                   : envs::conformance_preset(registry.domain_of(name));
    std::unique_ptr<envs::TaskSuite> suite;
    core::DemoSet demos;
    try {
      suite = envs::make_preset_suite(name, preset);
      demos = suite->generate(seed, nullptr);
    } catch (const std::exception& e) {
      std::printf("%-28s FAILED (building it or generating its demos at preset %s)\n  %s\n",
                  name.c_str(), preset.c_str(), e.what());
      ++failed;
      continue;
    }
    std::string picture;
    if (r.count("picture")) {
      std::string file = name;
      std::replace(file.begin(), file.end(), '/', '_');
      std::filesystem::create_directories(r["picture"].as<std::string>());
      picture = r["picture"].as<std::string>() + "/" + file + ".png";
    }
    const auto report = envs::check_conformance(*suite, demos, seed, picture);
    std::printf("%-28s %s (%d checks, %zu demos at preset %s)\n", name.c_str(),
                report.ok() ? "ok" : "FAILED", report.checks, demos.demos.size(), preset.c_str());
    for (const auto& n : report.notes) std::printf("  note: %s\n", n.c_str());
    for (const auto& f : report.failures)
      std::printf("  %s: %s\n", f.check.c_str(), f.message.c_str());
    failed += !report.ok();
  }
  std::printf("%zu suites checked, %d failed\n", names.size(), failed);
  return failed ? 1 : 0;
}

sigset_t stop_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  return set;
}

int run_cli(int argc, char** argv) {
  const std::string usage =
      "usage: itorl <command> [options]\n\n"
      "commands:\n"
      "  demos   generate the expert demonstrations of a suite into an HDF5 file\n"
      "  info    summarise a demo file\n"
      "  render  draw a demo (and an episode's obstacles) to PNG or SVG\n"
      "  train   train a method (daac, dcrl, trans_bc, cbmrl, ablations) on a suite's demos\n"
      "  eval    evaluate a trained run on seen, new_demo and new_map demos\n"
      "  plot    draw a run's learning curves\n"
      "  report  write a run's self-contained HTML page (tables, curves, episodes, config)\n"
      "  export  write a trained run's policy to a small folder (policy.json, policy.pt)\n"
      "  study   run methods x tasks x seeds and tabulate them (resumable; old name: suite)\n"
      "  check   check that suites keep the env contract (a new domain's first test)\n\n"
      "itorl <command> --help shows a command's options.\n";
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::cout << usage;
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  if (command == "demos") return command_demos(args);
  if (command == "info") return command_info(args);
  if (command == "render") return command_render(args);
  if (command == "train") return command_train(args);
  if (command == "eval") return command_eval(args);
  if (command == "plot") return command_plot(args);
  if (command == "report") return command_report(args);
  if (command == "export") return command_export(args);
  if (command == "study") return command_study(args);
  if (command == "suite") {  // its old name: still runs, and says the new one
    std::fprintf(stderr, "itorl: note: `itorl suite` is now `itorl study` (the same options)\n");
    return command_study(args);
  }
  if (command == "check") return command_check(args);
  throw core::Error("", "", "unknown command '" + command + "'\n" + usage);
}

}  // namespace itorl::tools
