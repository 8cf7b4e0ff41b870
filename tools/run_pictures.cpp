// A trained run drawn: render --run (an episode against its demo, its attention map), render
// --grid, and itorl plot (learning curves).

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
  std::printf(
      "wrote %s: %s after %d steps%s (episode seed %llu%s)\n", out.c_str(), drawn.outcome.c_str(),
      drawn.steps, drawn.summary.empty() ? "" : (", " + drawn.summary).c_str(),
      static_cast<unsigned long long>(seed), seed_note.empty() ? "" : (": " + seed_note).c_str());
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
                       " after " + std::to_string(drawn.steps) + " steps");
    colors.push_back(drawn.success ? core::Color{0.05, 0.5, 0.15, 1} : core::colors::kRed);
  }
  const int n = static_cast<int>(shown.size());
  const std::string title = fs::path(run).lexically_normal().filename().string() + ": " +
                            config.get<std::string>("method") + " on " + demos.spec.suite + ", " +
                            report + ": " + std::to_string(reached) + " of " + std::to_string(n) +
                            " episodes succeeded (" + std::to_string(n) + " of itorl eval's " +
                            std::to_string(evaluated) + ", spread evenly)";
  const int columns = n <= 4 ? n : (n <= 9 ? 3 : 4);
  save_grid(panels, captions, colors, columns, title, out);
  std::printf("wrote %s: %d of %d %s episodes succeeded (episodes", out.c_str(), reached, n,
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
  if (!fs::exists(run + "/config.json")) return title;
  try {
    const nlohmann::json c = core::read_json_file(run + "/config.json");
    title += ": " + c.at("method").get<std::string>() + " on " +
             c.at("suite").at("name").get<std::string>();
  } catch (const std::exception&) {  // core::Error (not JSON), or a json::exception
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
