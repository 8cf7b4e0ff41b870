#include "tools/study_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "algos/methods.h"
#include "core/atomic_file.h"
#include "core/curve.h"
#include "core/error.h"
#include "core/json_text.h"
#include "core/line_plot.h"
#include "core/metrics.h"
#include "envs/registry.h"

namespace itorl::tools {
namespace fs = std::filesystem;

namespace {

struct Cell {
  std::vector<double> values;
};

// Mean and sample standard deviation (n - 1; 0 for one value) of a non-empty list.
std::pair<double, double> mean_and_std(const std::vector<double>& v) {
  double mean = 0, var = 0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  for (double x : v) var += (x - mean) * (x - mean);
  return {mean, v.size() > 1 ? std::sqrt(var / static_cast<double>(v.size() - 1)) : 0.0};
}

// "mean ± standard error over seeds" (sample std / √n), as the study page shows it; table.csv
// keeps the sample std itself.
std::string mean_se(const std::vector<double>& v, int seeds) {
  if (v.empty()) return "–";
  const auto [mean, sd] = mean_and_std(v);
  char buf[64];
  // One seed has no spread to show: "± 0.00" would claim one.
  if (v.size() == 1)
    std::snprintf(buf, sizeof buf, "%.2f (n = 1)", mean);
  else
    std::snprintf(buf, sizeof buf, "%.2f ± %.2f", mean,
                  sd / std::sqrt(static_cast<double>(v.size())));
  std::string out = buf;
  if (static_cast<int>(v.size()) < seeds)
    out += " (" + std::to_string(v.size()) + "/" + std::to_string(seeds) + ")";
  return out;
}

// True if the run's method trains nothing (track and its variants). The registered method is
// the study's resolution, else the run's own config.json (the study page builds its runs from
// runs.csv, which names the row: a variant's name for a variant), else the row's name.
bool does_not_train(const StudyRun& r) {
  std::string base = r.resolved.is_object() ? r.resolved.value("method", std::string()) : "";
  if (base.empty() && fs::exists(r.dir + "/config.json"))
    base = core::read_json_file(r.dir + "/config.json").value("method", std::string());
  if (base.empty()) base = r.method;
  const auto& all = algos::methods();
  const auto it =
      std::find_if(all.begin(), all.end(), [&](const algos::Method& m) { return m.name == base; });
  return it != all.end() && it->algorithm == "none";
}

// One finished run's evaluations, from its metrics.csv: the env steps of each row and the
// success per split at it (NaN where the row has none).
struct Evaluations {
  std::vector<double> steps;
  std::map<std::string, std::vector<double>> success;
};

// One task's runs at equal env steps: the step count, whether every run evaluated exactly at
// it, and the rates per method and split.
struct AtSteps {
  double steps = 0;
  bool exact = true;
  std::map<std::string, std::map<std::string, Cell>> cells;
};

// Each finished run's evaluation at one env-step count per task, so that runs whose machines
// made different rates in the same minutes compare at the same env steps. `fewest` is the
// fewest env steps any of the task's finished runs reached (its last row). The step count is
// the largest all the runs evaluated at, when no run has more than one evaluation after it up
// to `fewest` (runs of one train.eval_every and train.envs: at most their final one); else
// (no step in common, or cadences that meet only far below `fewest`) it is `fewest`, each run
// at its last evaluation at or before it, `exact` false. A method that does not train (track)
// counts at its final evaluation and sets no step; a trained run with no metrics.csv, or with
// no evaluation at or before the step, is left out of its cells.
// `finals` is the first table's cells (task, method, split: the final evaluations).
std::map<std::string, AtSteps> at_equal_steps(
    const Study& s, const std::vector<StudyRun>& runs,
    const std::map<std::string, std::vector<std::string>>& task_splits,
    const std::map<std::string, std::map<std::string, std::map<std::string, Cell>>>& finals) {
  std::map<std::string, AtSteps> out;
  for (const auto& task : s.tasks) {
    std::vector<std::pair<const StudyRun*, Evaluations>> done;
    std::set<std::string> untrained;  // methods that do not train: track
    for (const auto& r : runs) {
      if (r.task != task || run_state(r) != RunState::kDone) continue;
      if (does_not_train(r)) {
        untrained.insert(r.method);
        continue;
      }
      if (!fs::exists(r.dir + "/metrics.csv")) continue;  // left out of its cells: (k/n)
      const core::MetricsTable m = core::read_metrics_csv(r.dir + "/metrics.csv");
      const std::vector<double> steps = m.column("env_steps");
      std::map<std::string, std::vector<double>> success;
      for (const auto& split : task_splits.at(task))
        if (std::find(m.columns.begin(), m.columns.end(), "success_" + split) != m.columns.end())
          success[split] = m.column("success_" + split);
      Evaluations e;  // the rows with a step count
      for (size_t i = 0; i < steps.size(); ++i) {
        if (!std::isfinite(steps[i])) continue;
        e.steps.push_back(steps[i]);
        for (const auto& [split, v] : success) e.success[split].push_back(v[i]);
      }
      if (!e.steps.empty()) done.emplace_back(&r, std::move(e));
    }
    if (done.empty()) continue;  // (untrained runs alone: the first table has them)
    std::set<double> common(done.front().second.steps.begin(), done.front().second.steps.end());
    double fewest = INFINITY;
    for (const auto& [r, e] : done) {
      std::set<double> both;
      for (double x : e.steps)
        if (common.count(x)) both.insert(x);
      common = std::move(both);
      fewest = std::min(fewest, *std::max_element(e.steps.begin(), e.steps.end()));
    }
    AtSteps& a = out[task];
    a.exact = !common.empty();
    if (a.exact)
      for (const auto& [r, e] : done) {
        std::set<double> after;  // distinct steps: a run may have evaluated twice at its end
        for (double x : e.steps)
          if (x > *common.rbegin() && x <= fewest) after.insert(x);
        a.exact &= after.size() <= 1;
      }
    a.steps = a.exact ? *common.rbegin() : fewest;
    for (const auto& [r, e] : done) {
      // The row at the largest env steps not past a.steps (the later of two at one step: a
      // run evaluated again after its final.json was removed). A run whose first evaluation
      // came after it has none and is left out of the cell.
      std::optional<size_t> row;
      for (size_t i = 0; i < e.steps.size(); ++i)
        if (e.steps[i] <= a.steps && (!row || e.steps[i] >= e.steps[*row])) row = i;
      if (!row) continue;
      for (const auto& [split, v] : e.success)
        if (std::isfinite(v[*row])) a.cells[r->method][split].values.push_back(v[*row]);
    }
    // A method that does not learn is the same at every step count: its final evaluations.
    for (const std::string& method : untrained) {
      const auto t = finals.find(task);
      if (t == finals.end()) continue;
      const auto m = t->second.find(method);
      if (m != t->second.end()) a.cells[method] = m->second;
    }
  }
  return out;
}

}  // namespace

std::pair<double, double> mean_and_standard_error(const std::vector<double>& success,
                                                  const std::vector<double>& success_se) {
  if (success.empty() || success.size() != success_se.size())
    throw core::Error("", "", "expected one standard error per success rate, and at least one");
  const auto [mean, std] = mean_and_std(success);
  if (success.size() > 1) return {mean, std / std::sqrt(static_cast<double>(success.size()))};
  return {mean, success_se.front()};
}

core::LinePlot task_curves(const std::string& task, const std::string& split,
                           const std::vector<std::string>& methods,
                           const std::vector<StudyRun>& runs, size_t* drawn_out, CurveX x_axis) {
  const bool minutes = x_axis == CurveX::kMinutes;
  core::LinePlot plot(task + ": " + split + " success, mean over seeds",
                      minutes ? "training minutes" : "env steps (thousands)", "success");
  size_t k = 0, drawn = 0;
  double x_lo = INFINITY, x_hi = -INFINITY;  // what the trained curves span
  const auto spans = [&](const std::vector<double>& x) {
    for (double v : x)
      if (std::isfinite(v)) x_lo = std::min(x_lo, v), x_hi = std::max(x_hi, v);
  };
  // A method that does not train (track) has one evaluation per run: its mean over seeds is
  // drawn as a level line across the trained curves, the floor they are read against.
  struct Floor {
    std::string method;
    double mean;
    size_t color;
  };
  std::vector<Floor> floors;
  for (const auto& method : methods) {
    std::vector<double> finals;
    bool untrained = false;
    for (const auto& r : runs) {
      if (r.task != task || r.method != method || run_state(r) != RunState::kDone) continue;
      if (!does_not_train(r)) continue;
      untrained = true;
      const nlohmann::json f = core::read_json_file(r.dir + "/final.json");
      if (f.contains(split) && f[split].contains("success"))
        finals.push_back(f[split]["success"].get<double>());
    }
    if (untrained && !finals.empty()) {
      double mean = 0;
      for (double v : finals) mean += v;
      floors.push_back({method, mean / static_cast<double>(finals.size()), k});
    }
    if (untrained) {
      ++k;
      continue;
    }
    std::vector<core::Curve> curves;  // one per seed
    for (const auto& r : runs) {
      // The runs the table has: an unfinished seed would cut every seed's curve short
      // (mean_curve keeps the range all of them cover).
      if (r.task != task || r.method != method || run_state(r) != RunState::kDone ||
          !fs::exists(r.dir + "/metrics.csv"))
        continue;
      const core::MetricsTable m = core::read_metrics_csv(r.dir + "/metrics.csv");
      core::Curve c{m.column(minutes ? "elapsed_s" : "env_steps"), m.column("success_" + split)};
      for (double& x : c.x) x /= minutes ? 60 : 1000;
      curves.push_back(std::move(c));
    }
    for (const auto& c : curves) spans(c.x);
    const core::Curve mean = core::mean_curve(curves);
    if (!mean.x.empty()) {
      plot.add(method, mean.x, mean.y, core::series_color(k)), ++drawn;
    } else {
      // The seeds' evaluation times share no range (runs of very different speed, as on a
      // loaded machine): each seed is drawn on its own rather than none at all.
      for (size_t i = 0; i < curves.size(); ++i)
        if (!curves[i].x.empty())
          plot.add(method + " (run " + std::to_string(i + 1) + ")", curves[i].x, curves[i].y,
                   core::series_color(k)),
              ++drawn;
    }
    ++k;
  }
  if (drawn > 0)  // the floors need the trained curves' x range
    for (const Floor& f : floors)
      plot.add(f.method + " (no training)", {x_lo, x_hi}, {f.mean, f.mean},
               core::series_color(f.color));
  plot.set_y_range(0, 1);
  if (drawn_out) *drawn_out = drawn;
  return plot;
}

// table.md, table.csv, table_steps.csv, runs.csv, plots/<task>.png and, for a sweep of one numeric
// key, plots/<task>_sweep.png from the finished runs.
void write_results(const Study& s, const std::vector<StudyRun>& runs) {
  std::map<std::string, std::map<std::string, std::map<std::string, Cell>>> cells;  // t, m, split
  // The evaluation's standard error beside each of cells' rates (final.json's success_se, NaN
  // where it has none or a negative one), for the sweep plot's bars when a row has one seed.
  std::map<std::string, std::map<std::string, std::map<std::string, std::vector<double>>>> se_of;
  std::map<std::string, std::map<std::string, double>> parameters;  // task, method: final.json's
  std::map<std::string, std::vector<std::string>> task_splits;
  for (const auto& task : s.tasks)
    task_splits[task] = envs::SuiteRegistry::global().suite(task).splits;
  auto cell = [](double v, const char* format) {  // a CSV cell; empty when not measured
    if (!std::isfinite(v)) return std::string();
    char b[32];
    std::snprintf(b, sizeof b, format, v);
    return std::string(b);
  };
  int finished = 0;
  std::ostringstream per_run;  // runs.csv: every finished run's final evaluation and its budget
  per_run << "task,method,seed,env_steps,updates,minutes,seen,new_demo,new_map,seen_episodes,"
             "new_demo_episodes,new_map_episodes\n";
  for (const auto& r : runs) {
    if (run_state(r) != RunState::kDone) continue;
    const nlohmann::json j = core::read_json_file(r.dir + "/final.json");
    ++finished;
    if (j.contains("parameters") && j["parameters"].is_object() &&
        j["parameters"].value("total", nlohmann::json()).is_number())
      parameters[r.task][r.method] = j["parameters"]["total"].get<double>();
    std::map<std::string, double> success, episodes;  // per split
    for (const auto& split : task_splits[r.task]) {
      if (!j.contains(split)) continue;
      const nlohmann::json v =
          j[split].is_object() ? j[split].value("success", nlohmann::json()) : nlohmann::json();
      if (!v.is_number())
        throw core::Error(r.dir + "/final.json", split + ".success", "expected a number");
      cells[r.task][r.method][split].values.push_back(v.get<double>());
      success[split] = v.get<double>();
      const nlohmann::json n = j[split].value("episodes", nlohmann::json());
      if (n.is_number()) episodes[split] = n.get<double>();
      const nlohmann::json se = j[split].value("success_se", nlohmann::json());
      se_of[r.task][r.method][split].push_back(
          se.is_number() && se.get<double>() >= 0 ? se.get<double>() : NAN);
    }
    // Updates and training minutes from the run's last metrics row (its final evaluation).
    double updates = NAN, minutes = NAN;
    if (const std::optional<LoggedRow> last = last_logged(r.dir)) {
      updates = last->updates;
      minutes = last->minutes;
    }
    auto split_cell = [&](const std::map<std::string, double>& of, const char* split,
                          const char* format) {
      const auto it = of.find(split);
      return it == of.end() ? std::string() : cell(it->second, format);
    };
    per_run << r.task << "," << r.method << "," << r.seed << ","
            << j.value("env_steps", nlohmann::json(0)).get<int64_t>() << ","
            << cell(updates, "%.0f") << "," << cell(minutes, "%.2f");
    for (const char* split : {"seen", "new_demo", "new_map"})
      per_run << "," << split_cell(success, split, "%.4f");
    for (const char* split : {"seen", "new_demo", "new_map"})
      per_run << "," << split_cell(episodes, split, "%.0f");
    per_run << "\n";
  }
  core::write_file_atomic(s.out + "/runs.csv", per_run.str());
  const int seeds = static_cast<int>(s.seeds.size());
  std::ostringstream md, csv;
  md << "# " << s.name << "\n\nSuccess rate, mean ± standard error over " << seeds
     << " seeds (sample std / √n, as the study page; table.csv has the std; final evaluation of "
        "each run; (k/n): only k of n seeds finished; n = 1: one seed, no spread). "
     << finished << " of " << runs.size() << " runs finished.\n\n| method |";
  std::string rule = "|---|";
  for (const auto& task : s.tasks)
    for (const auto& split : task_splits[task]) {
      md << " " << envs::SuiteRegistry::global().suite(task).label << " " << split << " |";
      rule += "---|";
    }
  md << "\n" << rule << "\n";
  csv << "task,method,split,mean,std,seeds\n";
  for (const auto& method : s.methods) {
    md << "| " << method << " |";
    for (const auto& task : s.tasks)
      for (const auto& split : task_splits[task]) {
        const auto& v = cells[task][method][split].values;
        md << " " << mean_se(v, seeds) << " |";
        if (v.empty()) continue;
        const auto [mean, sd] = mean_and_std(v);
        char line[256];
        std::snprintf(line, sizeof line, "%s,%s,%s,%.4f,%.4f,%zu\n", task.c_str(), method.c_str(),
                      split.c_str(), mean, sd, v.size());
        csv << line;
      }
    md << "\n";
  }
  // The same at equal env steps (table_steps.csv: task,method,split,env_steps,exact,mean,std,
  // seeds; exact 0 for `at most`; track's rows carry the task's step and exact with their final
  // evaluation; a task whose finished runs are all track's has none).
  const std::map<std::string, AtSteps> at = at_equal_steps(s, runs, task_splits, cells);
  std::ostringstream steps_csv;
  steps_csv << "task,method,split,env_steps,exact,mean,std,seeds\n";
  if (!at.empty()) {
    md << "\n## At equal env steps\n\nEach finished run's evaluation at the same env steps per "
          "task, since the same minutes reach fewer on a slower machine (for BC, env steps "
          "count its updates on SAC's schedule). `at N`: the largest step all the task's "
          "trained runs evaluated at. `at most N`: some run evaluated more than once after it, "
          "up to the fewest env steps any run reached, and each run is at its last evaluation "
          "at or before that fewest. A method that does not train (`track`) is at its final "
          "evaluation. Mean ± standard error over seeds (sample std / √n); (k/n): k of n seeds "
          "have an evaluation "
          "there.\n\n"
          "| method |";
    std::string steps_rule = "|---|";
    for (const auto& task : s.tasks) {
      const auto a = at.find(task);
      if (a == at.end()) continue;
      char at_label[48];
      std::snprintf(at_label, sizeof at_label, "%s %.0f", a->second.exact ? "at" : "at most",
                    a->second.steps);
      for (const auto& split : task_splits[task]) {
        md << " " << envs::SuiteRegistry::global().suite(task).label << " " << split << " "
           << at_label << " |";
        steps_rule += "---|";
      }
    }
    md << "\n" << steps_rule << "\n";
    const std::vector<double> none;
    for (const auto& method : s.methods) {
      md << "| " << method << " |";
      for (const auto& task : s.tasks) {
        const auto a = at.find(task);
        if (a == at.end()) continue;
        const auto m = a->second.cells.find(method);
        for (const auto& split : task_splits[task]) {
          const auto& v = m == a->second.cells.end() || !m->second.count(split)
                              ? none
                              : m->second.at(split).values;
          md << " " << mean_se(v, seeds) << " |";
          if (v.empty()) continue;
          const auto [mean, sd] = mean_and_std(v);
          char line[256];
          std::snprintf(line, sizeof line, "%s,%s,%s,%.0f,%d,%.4f,%.4f,%zu\n", task.c_str(),
                        method.c_str(), split.c_str(), a->second.steps, a->second.exact ? 1 : 0,
                        mean, sd, v.size());
          steps_csv << line;
        }
      }
      md << "\n";
    }
  }
  core::write_file_atomic(s.out + "/table.md", md.str());
  core::write_file_atomic(s.out + "/table.csv", csv.str());
  core::write_file_atomic(s.out + "/table_steps.csv", steps_csv.str());

  // One plot per task: the held-out success (new_demo; new_map for multi-map tasks) of every
  // method against training minutes (the budget every run shares; env steps per minute differ
  // by method, BC's iterations being far cheaper), the mean over seeds with each seed
  // interpolated at the others' evaluation times (core::mean_curve); and the same against env
  // steps (plots/<task>_steps.png: sample efficiency, whatever the machine's rate).
  fs::create_directories(s.out + "/plots");
  for (const auto& task : s.tasks)
    for (const CurveX x : {CurveX::kMinutes, CurveX::kEnvSteps}) {
      size_t drawn = 0;
      const core::LinePlot plot =
          task_curves(task, task_splits[task].back(), s.methods, runs, &drawn, x);
      if (drawn == 0) continue;
      plot.save(s.out + "/plots/" + task_dir(task) + (x == CurveX::kMinutes ? "" : "_steps") +
                ".png");
    }

  // A sweep of one numeric key: final success against the swept value (log x when every value
  // is positive, as the paper's scaling plots), per task, a series per method and split, each
  // point the mean over the finished seeds with its standard error as a bar (over seeds, or the
  // one evaluation's binomial error).
  if (s.sweep.size() != 1) return;
  const std::string key = s.sweep.begin().key();
  bool numeric = true, positive = true;
  for (const auto& v : s.sweep.begin().value()) {
    numeric &= v.is_number();
    positive &= v.is_number() && v.get<double>() > 0;
  }
  if (!numeric) return;
  for (const auto& task : s.tasks) {
    core::LinePlot plot(task + ": final success against " + key + ", mean ± s.e.", key, "success");
    std::vector<std::string> origins;  // the methods the rows were made from, in order
    for (const auto& row : s.methods)
      if (std::find(origins.begin(), origins.end(), s.swept.at(row).from) == origins.end())
        origins.push_back(s.swept.at(row).from);
    // One series per origin and split: (x of a row, mean success) over the rows that have one.
    const auto add_series =
        [&](core::LinePlot& target,
            const std::function<std::optional<double>(const std::string&)>& x_of) {
          size_t k = 0, drawn = 0;
          for (const auto& origin : origins)
            for (const auto& split : task_splits[task]) {
              std::vector<std::pair<double, std::pair<double, double>>> points;  // x, mean, se
              for (const auto& row : s.methods) {
                const auto& v = cells[task][row][split].values;
                const std::optional<double> x = x_of(row);
                if (s.swept.at(row).from != origin || v.empty() || !x) continue;
                points.emplace_back(*x, mean_and_standard_error(v, se_of[task][row][split]));
              }
              std::sort(points.begin(), points.end());
              std::vector<double> xs, ys, se;
              for (const auto& [a, b] : points)
                xs.push_back(a), ys.push_back(b.first), se.push_back(b.second);
              if (!xs.empty())
                target.add(origin + " " + split, xs, ys, core::series_color(k), se), ++drawn;
              ++k;
            }
          return drawn;
        };
    if (add_series(plot, [&](const std::string& row) -> std::optional<double> {
          return s.swept.at(row).values.front().get<double>();
        }) == 0)
      continue;
    plot.set_y_range(0, 1);
    plot.set_log_x(positive);
    plot.save(s.out + "/plots/" + task_dir(task) + "_sweep.png");

    // When the rows differ in size (a swept width or depth): success against the parameter
    // count (actor and one critic, final.json), log x, as the paper's model-size plot.
    std::set<double> sizes;
    for (const auto& [row, n] : parameters[task]) sizes.insert(n);
    if (sizes.size() < 2) continue;
    core::LinePlot by_size(
        task + ": final success against parameters (actor + critic), mean ± s.e.",
        "parameters (millions)", "success");
    add_series(by_size, [&](const std::string& row) -> std::optional<double> {
      const auto n = parameters[task].find(row);
      if (n == parameters[task].end()) return std::nullopt;
      return n->second / 1e6;
    });
    by_size.set_y_range(0, 1);
    by_size.set_log_x(true);
    by_size.save(s.out + "/plots/" + task_dir(task) + "_sweep_parameters.png");
  }
}

}  // namespace itorl::tools
