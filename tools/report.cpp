// itorl report: one self-contained report.html (inline SVG, no network, no script).
// --run DIR: a run's final table per split, learning curves, a few held-out episodes, config.
// --study DIR: a study's table (Table 1/2 layout, the paper's values beside, standard errors),
// its curves per task, and a page per run, linked.

#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <cxxopts.hpp>

#include "algos/evaluator.h"
#include "algos/methods.h"
#include "algos/policy_file.h"
#include "algos/run_networks.h"
#include "core/atomic_file.h"
#include "core/data_files.h"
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
#include "tools/cli_args.h"
#include "tools/commands.h"
#include "tools/study_report.h"

namespace itorl::tools {
using namespace experiment;  // the run layer, which the command line parses and prints around
namespace fs = std::filesystem;

namespace {

std::string escape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

// An SVG file written by cairo, ready to sit inline in a page beside others: its XML header
// gone and its ids (glyphs, clips: the same names in every file) made unique with `prefix`.
std::string inline_svg(const std::string& path, const std::string& prefix) {
  std::string svg = core::read_file(path);
  const size_t start = svg.find("<svg");
  if (start == std::string::npos) throw core::Error(path, "", "not an SVG picture");
  svg = svg.substr(start);
  const auto replace_all = [&](const std::string& from, const std::string& to) {
    for (size_t at = svg.find(from); at != std::string::npos; at = svg.find(from, at + to.size()))
      svg.replace(at, from.size(), to);
  };
  replace_all("id=\"", "id=\"" + prefix);
  replace_all("href=\"#", "href=\"#" + prefix);
  replace_all("url(#", "url(#" + prefix);
  return svg;
}

std::string number(double v, const char* format = "%.3f") {
  if (!std::isfinite(v)) return "–";
  char text[32];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

struct Page {
  std::string body;
  int pictures = 0;     // SVGs drawn
  int inlined = 0;      // SVGs in the page (each its own id prefix)
  std::string scratch;  // a folder for the SVGs drawn on the way (removed at the end)
  std::string next_svg() { return scratch + "/" + std::to_string(pictures++) + ".svg"; }
  void add_svg(const std::string& path, const std::string& caption) {
    body += "<figure>" + inline_svg(path, "s" + std::to_string(inlined++) + "-") + "<figcaption>" +
            escape(caption) + "</figcaption></figure>\n";
  }
};

const char* kStyle =
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
    "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:4px 10px;"
    "text-align:right}th{background:#eee}td:first-child,th:first-child{text-align:left}"
    "figure{display:inline-block;margin:0.5em;vertical-align:top}svg{max-width:100%;height:auto}"
    "pre{background:#f6f6f6;padding:1em;overflow:auto;font-size:12px}"
    ".paper{color:#777;font-size:90%}.wide{overflow-x:auto}";

void write_page(const std::string& out, const std::string& title, const Page& page) {
  const std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
      "<title>" +
      escape(title) + " — itorl report</title><style>" + kStyle + "</style></head>\n<body>\n" +
      page.body + "</body></html>\n";
  core::write_file_atomic(out, html);
  std::printf("wrote %s (%.0f kB, %d pictures)\n", out.c_str(), html.size() / 1e3, page.inlined);
}

// The final table: the run's final.json, or its latest evaluation while unfinished.
nlohmann::json final_eval(const std::string& run, std::string& where) {
  if (fs::exists(run + "/final.json")) {
    where = "final evaluation (final.json)";
    return core::read_json_file(run + "/final.json");
  }
  int64_t latest = -1;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(run + "/eval", ec)) {
    const std::string stem = e.path().stem().string();
    char* end = nullptr;
    const long long step = std::strtoll(stem.c_str(), &end, 10);
    if (e.path().extension() == ".json" && end && *end == '\0' && step > latest) latest = step;
  }
  if (latest < 0) return nlohmann::json();
  where = "latest evaluation (eval/" + std::to_string(latest) + ".json; the run is unfinished)";
  return core::read_json_file(run + "/eval/" + std::to_string(latest) + ".json");
}

void add_curves(Page& page, const std::string& run, const std::string& name) {
  const core::MetricsTable m = core::read_metrics_csv(run + "/metrics.csv");
  if (m.rows.empty()) {
    page.body += "<p>No evaluation yet: metrics.csv has no rows.</p>\n";
    return;
  }
  const auto steps = m.column("env_steps");
  const auto has = [&](const std::string& c) {
    return std::find(m.columns.begin(), m.columns.end(), c) != m.columns.end();
  };
  const auto finite = [](const std::vector<double>& y) {
    return std::any_of(y.begin(), y.end(), [](double v) { return std::isfinite(v); });
  };
  core::LinePlot success(name + ": success per split", "env steps", "success");
  size_t k = 0;
  for (const auto& [column, label] :
       std::vector<std::pair<std::string, std::string>>{{"success_seen", "seen"},
                                                        {"success_new_demo", "new_demo"},
                                                        {"success_new_map", "new_map"},
                                                        {"train_success", "train (stoch.)"}}) {
    if (has(column) && finite(m.column(column)))
      success.add(label, steps, m.column(column), core::series_color(k));
    ++k;
  }
  success.set_y_range(0, 1);
  std::string path = page.next_svg();
  success.save(path);
  page.add_svg(path, "Success per split at each evaluation (metrics.csv).");
  std::vector<core::LinePlot> panels;
  for (const auto& [column, label] :
       std::vector<std::pair<std::string, std::string>>{{"critic_loss", "critic loss"},
                                                        {"actor_loss", "actor loss"},
                                                        {"bc_loss", "behaviour cloning loss"},
                                                        {"alpha", "temperature alpha"},
                                                        {"entropy", "policy entropy"}}) {
    if (!has(column) || !finite(m.column(column))) continue;
    panels.emplace_back(name + ": " + label, "env steps", "");
    panels.back().add(column, steps, m.column(column), core::series_color(panels.size()));
  }
  if (panels.empty()) return;
  std::vector<const core::LinePlot*> list;
  for (const auto& p : panels) list.push_back(&p);
  path = page.next_svg();
  core::save_panels(list, path, 720, 220);
  page.add_svg(path, "Losses and temperature, means since the previous evaluation.");
}

// `count` of itorl eval's episodes on new_demo, new_map, else seen (their demos, worlds and
// starts), spread evenly over the evaluation, as `itorl render --run --grid` picks them: the
// pictures show the success rate, not the first few demos; a line says how many succeeded.
void add_episodes(Page& page, const std::string& run, const nlohmann::json& config, int count) {
  if (count <= 0) return;
  if (algos::method(config.at("method").get<std::string>()).algorithm == "none") {
    page.body += "<p>" + escape(config.at("method").get<std::string>()) +
                 " has no networks: no episode pictures.</p>\n";
    return;
  }
  if (!fs::exists(run + "/checkpoints/latest.pt") &&
      !algos::is_policy_folder(algos::kept_policy_folder(run))) {
    page.body +=
        "<p>No checkpoint in the folder (checkpoints/latest.pt) and no kept policy (policy/): no "
        "episode pictures.</p>\n";
    return;
  }
  // As `itorl eval --run` does: a committed run (a suite's keep_policy) has its policy/ but
  // neither checkpoints nor demos.h5; its demos are made again and checked against the policy.
  const core::Config run_config = load_run_config(run + "/config.json", {});
  const core::DemoSet demos = run_demo_set(run, run_config);
  const TrainedActor policy = load_trained_actor(run, run_config, demos);
  const auto suite = envs::make_suite(demos.spec, run + "/demos.h5");
  const auto eval = run_config.at("eval").get<algos::EvalOptions>();
  for (const char* name : {"new_demo", "new_map", core::kSplitTrain}) {
    const auto in = demos.indices(name);
    if (in.empty()) continue;
    const std::string split = algos::report_name(name);
    int evaluated = 0;
    const std::vector<EvalEpisode> shown =
        shown_eval_episodes(demos, name, eval.episodes, count, &evaluated);
    page.body += "<h2>Episodes on " + split + " demos (" + escape(policy.source) + ")</h2>\n";
    const size_t summary = page.body.size();  // the count goes here once the episodes have run
    int reached = 0;
    for (const EvalEpisode& e : shown) {
      const std::string picture = page.next_svg(), attention = page.next_svg();
      const std::string title = split + " demo " + std::to_string(e.place);
      const EpisodeDrawing drawn = draw_eval_episode(
          *policy.actor, algos::policy_bounds(suite->spec(), run_config.values()), *suite, *e.demo,
          eval, e.episode, title, demos.spec.suite + ", " + title, 480, picture, attention);
      reached += drawn.success;
      page.add_svg(picture, title + " (itorl eval's episode " + std::to_string(e.episode) +
                                "): " + drawn.outcome + " after " + std::to_string(drawn.steps) +
                                " steps.");
      if (drawn.attention)
        page.add_svg(attention, title + ": attention of the actor's last layer, mean over heads.");
    }
    page.body.insert(summary, "<p>" + std::to_string(reached) + " of these " +
                                  std::to_string(shown.size()) +
                                  " episodes succeeded: itorl eval's episodes " +
                                  "spread evenly over its " + std::to_string(evaluated) +
                                  " on this split, each in its own world and start.</p>\n");
    return;
  }
}

void write_run_report(const std::string& run, const std::string& out, int episodes) {
  if (!fs::exists(run + "/config.json"))
    throw core::Error(run + "/config.json", "--run", "not a run folder (no config.json)");
  const nlohmann::json config = core::read_json_file(run + "/config.json");
  fs::path folder = fs::path(run).lexically_normal();
  if (folder.filename().empty()) folder = folder.parent_path();
  const std::string name = folder.filename().string();
  const std::string method = config.at("method").get<std::string>();
  const std::string suite = config.at("suite").at("name").get<std::string>();

  Page page;
  const core::ScratchFolder scratch(out, "report");
  page.scratch = scratch.dir();

  page.body += "<h1>" + escape(name) + ": " + escape(method) + " on " + escape(suite) + "</h1>\n";
  std::string where;
  const nlohmann::json eval = final_eval(run, where);
  if (eval.is_null()) {
    page.body += "<p>No evaluation yet.</p>\n";
  } else {
    page.body += "<p>At " + std::to_string(eval.value("env_steps", int64_t{0})) +
                 " env steps, the " + escape(where) + ".</p>\n";
    page.body +=
        "<table id=\"final\"><tr><th>split</th><th>success</th><th>± s.e.</th><th>return</th>"
        "<th>length</th><th>episodes</th></tr>\n";
    for (const char* split : {"seen", "new_demo", "new_map"}) {
      if (!eval.contains(split)) continue;
      const nlohmann::json& r = eval[split];
      page.body += std::string("<tr data-split=\"") + split + "\"><td>" + split + "</td><td>" +
                   number(r.value("success", NAN)) + "</td><td>" +
                   number(r.value("success_se", NAN)) + "</td><td>" +
                   number(r.value("return", NAN), "%.2f") + "</td><td>" +
                   number(r.value("length", NAN), "%.1f") + "</td><td>" +
                   std::to_string(r.value("episodes", 0)) + "</td></tr>\n";
    }
    page.body += "</table>\n";
  }
  page.body += "<h2>Learning curves</h2>\n";
  if (fs::exists(run + "/metrics.csv"))
    add_curves(page, run, name);
  else
    page.body += "<p>No metrics.csv yet.</p>\n";
  add_episodes(page, run, config, episodes);
  page.body += "<h2>Config</h2>\n<pre>" + escape(config.dump(2)) + "</pre>\n";
  write_page(out, name, page);
}

// A CSV written by itorl (no quoting): its header and rows of cells.
struct Csv {
  std::vector<std::string> columns;
  std::vector<std::map<std::string, std::string>> rows;
};
Csv read_csv(const std::string& path) {
  Csv csv;
  std::istringstream in(core::read_file(path));
  std::string line;
  if (!std::getline(in, line)) throw core::Error(path, "", "empty (no header)");
  csv.columns = core::split_csv(line);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const auto cells = core::split_csv(line);
    if (cells.size() != csv.columns.size())
      throw core::Error(path, "",
                        "a row of " + std::to_string(cells.size()) + " cells under " +
                            std::to_string(csv.columns.size()) + " columns");
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < cells.size(); ++i) row[csv.columns[i]] = cells[i];
    csv.rows.push_back(std::move(row));
  }
  return csv;
}
const std::string& cell(const std::map<std::string, std::string>& row, const std::string& column,
                        const std::string& path) {
  const auto it = row.find(column);
  if (it == row.end()) throw core::Error(path, column, "no such column");
  return it->second;
}

void write_study_report(const std::string& dir, const std::string& out, int episodes) {
  const std::string table_path = dir + "/table.csv", runs_path = dir + "/runs.csv";
  if (!fs::exists(table_path) || !fs::exists(runs_path))
    throw core::Error(
        dir, "--study",
        "not a study's folder (no table.csv and runs.csv: `itorl study` writes them)");
  const Csv table = read_csv(table_path), run_rows = read_csv(runs_path);
  fs::path folder = fs::path(dir).lexically_normal();
  if (folder.filename().empty()) folder = folder.parent_path();
  const std::string name = folder.filename().string();
  const nlohmann::json paper =
      core::read_json_file(core::data_file("paper/tables.json", "--study"))["success"];

  // Rows and columns in the order table.csv has them (the study's).
  std::vector<std::string> methods, tasks;
  std::map<std::string, std::vector<std::string>> splits;
  std::map<std::string, std::map<std::string, std::string>> cells;  // task/split → method → td
  const auto add_unique = [](std::vector<std::string>& v, const std::string& x) {
    if (std::find(v.begin(), v.end(), x) == v.end()) v.push_back(x);
  };
  for (const auto& r : table.rows) {
    const std::string &task = cell(r, "task", table_path), &method = cell(r, "method", table_path),
                      &split = cell(r, "split", table_path);
    add_unique(methods, method);
    add_unique(tasks, task);
    add_unique(splits[task], split);
    const double mean = std::stod(cell(r, "mean", table_path));
    const double sd = std::stod(cell(r, "std", table_path));
    const int n = std::stoi(cell(r, "seeds", table_path));
    std::string td = "<td data-task=\"" + escape(task) + "\" data-method=\"" + escape(method) +
                     "\" data-split=\"" + split + "\" data-mean=\"" + cell(r, "mean", table_path) +
                     "\">" + number(mean, "%.2f");
    if (n > 1) td += " ± " + number(sd / std::sqrt(n), "%.2f");
    const auto p = paper.find(task);
    if (p != paper.end() && p->contains(method) && (*p)[method].contains(split))
      td += "<br><span class=\"paper\">paper " +
            number((*p)[method][split]["mean"].get<double>(), "%.2f") + "</span>";
    cells[task + "\n" + split][method] = td + "</td>";
  }

  Page page;
  const core::ScratchFolder scratch(out, "report");
  page.scratch = scratch.dir();
  page.body += "<h1>" + escape(name) +
               "</h1>\n<p>Success rate of each method's final "
               "evaluation, mean ± standard error over seeds (sample std / √n, from table.csv), "
               "with the paper's value below where it has one (Table 1 and 2, "
               "data/paper/tables.json). " +
               std::to_string(run_rows.rows.size()) + " finished runs.</p>\n";
  // The suite's short label ("multi/obs/coord") where it is registered (not a plugin's).
  const auto label_of = [](const std::string& task) {
    return envs::SuiteRegistry::global().has_suite(task)
               ? envs::SuiteRegistry::global().suite(task).label
               : task;
  };
  // A table of `of` (task/split → method → td): a column per task and split, a row per method.
  // `at` (task → the text after the split in its header) names the tasks it has; all if null.
  const auto add_table = [&](const std::string& id,
                             std::map<std::string, std::map<std::string, std::string>>& of,
                             const std::map<std::string, std::string>* at) {
    const auto has = [&](const std::string& task) { return !at || at->count(task); };
    page.body += "<div class=\"wide\"><table id=\"" + id + "\"><tr><th>method</th>";
    for (const auto& task : tasks) {
      if (!has(task)) continue;
      for (const auto& split : splits[task])
        page.body += "<th title=\"" + escape(task) + "\">" + escape(label_of(task)) + "<br>" +
                     split + (at ? " " + escape(at->at(task)) : "") + "</th>";
    }
    page.body += "</tr>\n";
    for (const auto& method : methods) {
      page.body += "<tr><td>" + escape(method) + "</td>";
      for (const auto& task : tasks) {
        if (!has(task)) continue;
        for (const auto& split : splits[task]) {
          const auto& row = of[task + "\n" + split];
          const auto it = row.find(method);
          page.body += it == row.end() ? "<td>–</td>" : it->second;
        }
      }
      page.body += "</tr>\n";
    }
    page.body += "</table></div>\n";
  };
  add_table("results", cells, nullptr);

  // The same at equal env steps (table_steps.csv; a study reported before it existed has none).
  const std::string steps_path = dir + "/table_steps.csv";
  const Csv at = fs::exists(steps_path) ? read_csv(steps_path) : Csv();
  if (!at.rows.empty()) {
    std::map<std::string, std::string> at_label;                    // task → "at N"
    std::map<std::string, std::map<std::string, std::string>> tds;  // task/split → method → td
    for (const auto& r : at.rows) {
      const std::string &task = cell(r, "task", steps_path),
                        &method = cell(r, "method", steps_path),
                        &split = cell(r, "split", steps_path);
      at_label[task] = (cell(r, "exact", steps_path) == "1" ? "at " : "at most ") +
                       cell(r, "env_steps", steps_path);
      const int n = std::stoi(cell(r, "seeds", steps_path));
      std::string td = "<td data-table=\"at_steps\" data-task=\"" + escape(task) +
                       "\" data-method=\"" + escape(method) + "\" data-split=\"" + split +
                       "\" data-mean=\"" + cell(r, "mean", steps_path) + "\">" +
                       number(std::stod(cell(r, "mean", steps_path)), "%.2f");
      if (n > 1) td += " ± " + number(std::stod(cell(r, "std", steps_path)) / std::sqrt(n), "%.2f");
      tds[task + "\n" + split][method] = td + "</td>";
    }
    page.body +=
        "<h2>At equal env steps</h2>\n<p>Each finished run's evaluation at the same env steps "
        "per task (table_steps.csv; <code>at N</code>: the largest step all of the task's runs "
        "evaluated at; <code>at most N</code>: each run's last evaluation at or before it), since "
        "the same minutes reach fewer on a slower machine; mean ± standard error over seeds.</p>\n";
    add_table("at_steps", tds, &at_label);
  }
  page.body += "<h2>Learning curves</h2>\n";

  std::vector<StudyRun> runs;
  for (const auto& r : run_rows.rows) {
    StudyRun run;
    run.task = cell(r, "task", runs_path);
    run.method = cell(r, "method", runs_path);
    run.seed = std::stoull(cell(r, "seed", runs_path));
    run.dir =
        dir + "/" + task_dir(run.task) + "/" + run.method + "/seed" + std::to_string(run.seed);
    runs.push_back(std::move(run));
  }
  for (const auto& task : tasks)
    for (const CurveX x : {CurveX::kMinutes, CurveX::kEnvSteps}) {
      size_t drawn = 0;
      const core::LinePlot plot = task_curves(task, splits[task].back(), methods, runs, &drawn, x);
      if (drawn == 0) continue;
      const std::string path = page.next_svg();
      plot.save(path);
      page.add_svg(path, task + ": " + splits[task].back() + " success against " +
                             (x == CurveX::kMinutes ? "training minutes" : "env steps") +
                             ", mean over seeds.");
    }
  page.body +=
      "<h2>Runs</h2>\n<table id=\"runs\"><tr><th>task</th><th>method</th><th>seed</th>"
      "<th>env steps</th><th>minutes</th><th>page</th></tr>\n";
  for (size_t i = 0; i < runs.size(); ++i) {
    const StudyRun& r = runs[i];
    std::string link = "–";
    if (fs::exists(r.dir + "/config.json")) {
      write_run_report(r.dir, r.dir + "/report.html", episodes);
      link = "<a href=\"" +
             escape(fs::relative(r.dir + "/report.html", fs::path(out).parent_path()).string()) +
             "\">report</a>";
    }
    page.body += "<tr><td>" + escape(r.task) + "</td><td>" + escape(r.method) + "</td><td>" +
                 std::to_string(r.seed) + "</td><td>" +
                 escape(cell(run_rows.rows[i], "env_steps", runs_path)) + "</td><td>" +
                 escape(cell(run_rows.rows[i], "minutes", runs_path)) + "</td><td>" + link +
                 "</td></tr>\n";
  }
  page.body += "</table>\n";
  write_page(out, name, page);
}

}  // namespace

int command_report(const std::vector<std::string>& args) {
  cxxopts::Options options("itorl report",
                           "Write one self-contained HTML page (inline SVG, no network, no "
                           "script) of a run: its final table per split, learning curves, "
                           "a few held-out episodes and its config.");
  options.add_options()("run", "run folder", cxxopts::value<std::string>())(
      "study", "a study's folder (itorl study's out: table.csv, runs.csv, the run folders)",
      cxxopts::value<std::string>())("out", "the page (default: <run or study>/report.html)",
                                     cxxopts::value<std::string>())(
      "episodes",
      "episode pictures (with attention maps): this many of itorl eval's held-out episodes, spread "
      "evenly",
      cxxopts::value<int>()->default_value("6"))("h,help", "show this help");
  const auto r = parse_args(options, "report", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  if (r.count("run") == r.count("study"))
    throw core::Error("", "report", "give --run DIR or --study DIR (see itorl report --help)");
  const std::string dir =
      r.count("run") ? r["run"].as<std::string>() : r["study"].as<std::string>();
  const std::string out = r.count("out") ? r["out"].as<std::string>() : dir + "/report.html";
  const int episodes = r["episodes"].as<int>();
  if (episodes < 0 || episodes > 100)
    throw core::Error("", "--episodes", "expected 0..100, got " + std::to_string(episodes));
  if (r.count("run"))
    write_run_report(dir, out, episodes);
  else
    write_study_report(dir, out, episodes);
  return 0;
}

}  // namespace itorl::tools
