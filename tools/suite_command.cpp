// itorl suite: methods × tasks × seeds, each an `itorl train` child process; resumable, several
// at a time; then table.md / table.csv (paper Table 1 layout) and one curve plot per task.

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include <cxxopts.hpp>
#include <nlohmann/json.hpp>

#include "algos/methods.h"
#include "core/atomic_file.h"
#include "core/curve.h"
#include "core/error.h"
#include "core/line_plot.h"
#include "core/metrics.h"
#include "envs/maze_suite.h"
#include "envs/task_suite.h"
#include "tools/cli_args.h"
#include "tools/commands.h"
#include "tools/config_schema.h"

namespace itorl::tools {
namespace fs = std::filesystem;

namespace {

volatile sig_atomic_t g_stop = 0;
void on_suite_signal(int) { g_stop = 1; }

struct SuiteSpec {
  std::string name, out;
  std::vector<std::string> methods, tasks;
  std::vector<uint64_t> seeds;
  nlohmann::json config = nlohmann::json::object();         // every run
  nlohmann::json method_config = nlohmann::json::object();  // method → overrides
  int parallel = 1;
};

struct RunSpec {
  std::string method, task, dir;
  uint64_t seed = 0;
  nlohmann::json config;
};

std::string task_dir(const std::string& task) {
  std::string s = task;
  std::replace(s.begin(), s.end(), '/', '_');
  return s;
}

template <class T>
T field(const nlohmann::json& j, const std::string& file, const char* key, T fallback) {
  if (!j.contains(key)) return fallback;
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw core::Error(file, key, std::string("wrong type: ") + e.what());
  }
}

SuiteSpec read_suite(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw core::Error(file, "", "cannot open the suite file");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw core::Error(file, "", std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object()) throw core::Error(file, "", "expected a JSON object");
  static const std::set<std::string> known = {"name",          "out",      "methods",
                                              "tasks",         "seeds",    "config",
                                              "method_config", "parallel", "description"};
  for (const auto& [key, value] : j.items())
    if (!known.count(key))
      throw core::Error(file, key,
                        "unknown key (known: name, description, out, methods, tasks, seeds, "
                        "config, method_config, parallel)");
  SuiteSpec s;
  s.name = field<std::string>(j, file, "name", fs::path(file).stem().string());
  s.out = field<std::string>(j, file, "out", "runs/suites/" + s.name);
  s.methods = field<std::vector<std::string>>(j, file, "methods", {});
  s.tasks = field<std::vector<std::string>>(j, file, "tasks", {});
  s.seeds = field<std::vector<uint64_t>>(j, file, "seeds", {});
  s.config = field<nlohmann::json>(j, file, "config", nlohmann::json::object());
  s.method_config = field<nlohmann::json>(j, file, "method_config", nlohmann::json::object());
  s.parallel = field<int>(j, file, "parallel", 1);
  if (s.methods.empty()) throw core::Error(file, "methods", "needs at least one method");
  if (s.tasks.empty()) throw core::Error(file, "tasks", "needs at least one task");
  if (s.seeds.empty()) throw core::Error(file, "seeds", "needs at least one seed");
  if (s.parallel < 1) throw core::Error(file, "parallel", "must be at least 1");
  if (!s.config.is_object()) throw core::Error(file, "config", "expected an object");
  for (const auto& m : s.methods) try {
      algos::method(m);
    } catch (const core::Error& e) {
      throw core::Error(file, "methods", e.message());
    }
  for (const auto& t : s.tasks)
    if (!envs::is_suite(t)) throw core::Error(file, "tasks", "unknown task '" + t + "'");
  auto unique = [&](const auto& list, const char* key) {
    for (size_t a = 0; a < list.size(); ++a)
      for (size_t b = a + 1; b < list.size(); ++b)
        if (list[a] == list[b])
          throw core::Error(file, key,
                            "lists the same entry twice (two runs would share a folder)");
  };
  unique(s.methods, "methods");
  unique(s.tasks, "tasks");
  unique(s.seeds, "seeds");
  for (const auto& [m, overrides] : s.method_config.items())
    if (std::find(s.methods.begin(), s.methods.end(), m) == s.methods.end() ||
        !overrides.is_object())
      throw core::Error(file, "method_config." + m,
                        "expected an object of config overrides for one of the suite's methods");
  return s;
}

std::vector<RunSpec> expand(const SuiteSpec& s, const std::string& file) {
  std::vector<RunSpec> runs;
  for (const auto& task : s.tasks)
    for (const auto& method : s.methods)
      for (uint64_t seed : s.seeds) {
        RunSpec r;
        r.method = method;
        r.task = task;
        r.seed = seed;
        r.dir = s.out + "/" + task_dir(task) + "/" + method + "/seed" + std::to_string(seed);
        r.config = s.config;
        if (s.method_config.contains(method)) r.config.merge_patch(s.method_config[method]);
        r.config["method"] = method;
        r.config["seed"] = seed;
        r.config["suite"]["name"] = task;
        runs.push_back(std::move(r));
      }
  // Every run's config must load before any run starts (a typo fails now, not in an hour).
  for (const auto& r : runs) {
    const std::string tmp = s.out + "/.check.json";
    fs::create_directories(s.out);
    core::write_file_atomic(tmp, r.config.dump(2) + "\n");
    try {
      load_config(tmp, {});
    } catch (const core::Error& e) {
      fs::remove(tmp);
      throw core::Error(file, e.field(), "run " + r.dir + ": " + e.message());
    }
    fs::remove(tmp);
  }
  return runs;
}

enum class State { kDone, kResume, kNew };
State run_state(const RunSpec& r) {
  if (fs::exists(r.dir + "/final.json")) return State::kDone;
  if (fs::exists(r.dir + "/checkpoints/latest.pt")) return State::kResume;
  return State::kNew;
}

// Starts `itorl train` for r, its output to r.dir/train.log; returns the child's pid.
pid_t launch(const RunSpec& r, State state) {
  // A new run starts clean: what a run that died before its first checkpoint left (metrics
  // rows, evaluations) would otherwise mix into this one.
  if (state == State::kNew) fs::remove_all(r.dir);
  fs::create_directories(r.dir);
  const std::string config_file = r.dir + "/suite_config.json";
  std::vector<std::string> args = {"itorl", "train", "--run", r.dir};
  if (state == State::kResume) {
    args.push_back("--resume");
  } else {
    core::write_file_atomic(config_file, r.config.dump(2) + "\n");
    args.push_back("--config");
    args.push_back(config_file);
  }
  const std::string log = r.dir + "/train.log";
  // Everything the child needs is prepared before fork: the child only calls
  // async-signal-safe functions. /proc/self/exe is this very binary, even if rebuilt meanwhile.
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw core::Error(r.dir, "", "cannot start a process (fork failed)");
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    execv("/proc/self/exe", argv.data());
    _exit(127);
  }
  return pid;
}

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

std::string mean_std(const std::vector<double>& v, int seeds) {
  if (v.empty()) return "–";
  const auto [mean, sd] = mean_and_std(v);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f ± %.2f", mean, sd);
  std::string out = buf;
  if (static_cast<int>(v.size()) < seeds)
    out += " (" + std::to_string(v.size()) + "/" + std::to_string(seeds) + ")";
  return out;
}

// table.md, table.csv, runs.csv and plots/<task>.png from the finished runs.
void write_results(const SuiteSpec& s, const std::vector<RunSpec>& runs) {
  std::map<std::string, std::map<std::string, std::map<std::string, Cell>>> cells;  // t, m, split
  std::map<std::string, std::vector<std::string>> task_splits;
  for (const auto& task : s.tasks) {
    bool multi = false, obstacles = false, coordinates = false;
    envs::parse_maze_name(task, &multi, &obstacles, &coordinates);
    task_splits[task] = multi ? std::vector<std::string>{"seen", "new_demo", "new_map"}
                              : std::vector<std::string>{"seen", "new_demo"};
  }
  auto cell = [](double v, const char* format) {  // a CSV cell; empty when not measured
    if (!std::isfinite(v)) return std::string();
    char b[32];
    std::snprintf(b, sizeof b, format, v);
    return std::string(b);
  };
  int finished = 0;
  std::ostringstream per_run;  // runs.csv: every finished run's final evaluation and its budget
  per_run << "task,method,seed,env_steps,updates,minutes,seen,new_demo,new_map\n";
  for (const auto& r : runs) {
    if (run_state(r) != State::kDone) continue;
    std::ifstream in(r.dir + "/final.json");
    const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (j.is_discarded()) throw core::Error(r.dir + "/final.json", "", "not valid JSON");
    ++finished;
    std::map<std::string, double> success;
    for (const auto& split : task_splits[r.task]) {
      if (!j.contains(split)) continue;
      const nlohmann::json v =
          j[split].is_object() ? j[split].value("success", nlohmann::json()) : nlohmann::json();
      if (!v.is_number())
        throw core::Error(r.dir + "/final.json", split + ".success", "expected a number");
      cells[r.task][r.method][split].values.push_back(v.get<double>());
      success[split] = v.get<double>();
    }
    // Updates and training minutes from the run's last metrics row (its final evaluation).
    double updates = NAN, minutes = NAN;
    if (fs::exists(r.dir + "/metrics.csv")) {
      const core::MetricsTable m = core::read_metrics_csv(r.dir + "/metrics.csv");
      if (!m.rows.empty()) {
        updates = m.column("updates").back();
        minutes = m.column("elapsed_s").back() / 60;
      }
    }
    auto split_cell = [&](const char* split) {
      const auto it = success.find(split);
      return it == success.end() ? std::string() : cell(it->second, "%.4f");
    };
    per_run << r.task << "," << r.method << "," << r.seed << ","
            << j.value("env_steps", nlohmann::json(0)).get<int64_t>() << ","
            << cell(updates, "%.0f") << "," << cell(minutes, "%.2f") << "," << split_cell("seen")
            << "," << split_cell("new_demo") << "," << split_cell("new_map") << "\n";
  }
  core::write_file_atomic(s.out + "/runs.csv", per_run.str());
  const int seeds = static_cast<int>(s.seeds.size());
  std::ostringstream md, csv;
  md << "# " << s.name << "\n\nSuccess rate, mean ± sample std over " << seeds
     << " seeds (final evaluation of each run; (k/n): only k of n seeds finished). " << finished
     << " of " << runs.size() << " runs finished.\n\n| method |";
  std::string rule = "|---|";
  for (const auto& task : s.tasks)
    for (const auto& split : task_splits[task]) {
      md << " " << task.substr(5) << " " << split << " |";
      rule += "---|";
    }
  md << "\n" << rule << "\n";
  csv << "task,method,split,mean,std,seeds\n";
  for (const auto& method : s.methods) {
    md << "| " << method << " |";
    for (const auto& task : s.tasks)
      for (const auto& split : task_splits[task]) {
        const auto& v = cells[task][method][split].values;
        md << " " << mean_std(v, seeds) << " |";
        if (v.empty()) continue;
        const auto [mean, sd] = mean_and_std(v);
        char line[256];
        std::snprintf(line, sizeof line, "%s,%s,%s,%.4f,%.4f,%zu\n", task.c_str(), method.c_str(),
                      split.c_str(), mean, sd, v.size());
        csv << line;
      }
    md << "\n";
  }
  core::write_file_atomic(s.out + "/table.md", md.str());
  core::write_file_atomic(s.out + "/table.csv", csv.str());

  // One plot per task: the held-out success (new_demo; new_map for multi-map tasks) of every
  // method against training minutes (the budget every run shares; env steps per minute differ
  // by method, BC's iterations being far cheaper), the mean over seeds with each seed
  // interpolated at the others' evaluation times (core::mean_curve).
  fs::create_directories(s.out + "/plots");
  for (const auto& task : s.tasks) {
    const std::string split = task_splits[task].back();
    core::LinePlot plot(task + ": " + split + " success, mean over seeds", "training minutes",
                        "success");
    size_t k = 0, drawn = 0;
    for (const auto& method : s.methods) {
      std::vector<core::Curve> curves;  // one per seed
      for (const auto& r : runs) {
        if (r.task != task || r.method != method || !fs::exists(r.dir + "/metrics.csv")) continue;
        const core::MetricsTable m = core::read_metrics_csv(r.dir + "/metrics.csv");
        core::Curve c{m.column("elapsed_s"), m.column("success_" + split)};
        for (double& x : c.x) x /= 60;
        curves.push_back(std::move(c));
      }
      const core::Curve mean = core::mean_curve(curves);
      if (!mean.x.empty()) plot.add(method, mean.x, mean.y, core::series_color(k)), ++drawn;
      ++k;
    }
    if (drawn == 0) continue;
    plot.set_y_range(0, 1);
    plot.save(s.out + "/plots/" + task_dir(task) + ".png");
  }
}

}  // namespace

int command_suite(const std::vector<std::string>& args) {
  cxxopts::Options options(
      "itorl suite",
      "Run methods x tasks x seeds (each an `itorl train`), skipping finished runs and resuming\n"
      "interrupted ones; then write table.md, table.csv, runs.csv and plots/<task>.png.");
  options.add_options()("suite", "suite file (JSON)", cxxopts::value<std::string>())(
      "parallel", "runs at a time (default: the suite's `parallel`)", cxxopts::value<int>())(
      "out", "output folder (default: the suite's `out`, else runs/suites/<name>)",
      cxxopts::value<std::string>())("list", "print every run and its state, run nothing")(
      "table", "only (re)write the table and plots from the finished runs")("h,help",
                                                                            "show this help");
  options.parse_positional({"suite"});
  options.positional_help("SUITE.json");
  const auto r = parse_args(options, "suite", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  if (!r.count("suite"))
    throw core::Error("", "suite", "missing SUITE.json (see itorl suite --help)");
  const std::string file = r["suite"].as<std::string>();
  SuiteSpec s = read_suite(file);
  if (r.count("out")) s.out = r["out"].as<std::string>();
  if (r.count("parallel")) s.parallel = r["parallel"].as<int>();
  if (s.parallel < 1) throw core::Error("", "--parallel", "must be at least 1");
  const std::vector<RunSpec> runs = expand(s, file);

  std::vector<std::pair<const RunSpec*, State>> todo;
  int done = 0;
  for (const auto& run : runs) {
    const State st = run_state(run);
    if (r.count("list"))
      std::printf("%-9s %s\n",
                  st == State::kDone     ? "finished"
                  : st == State::kResume ? "resume"
                                         : "new",
                  run.dir.c_str());
    if (st == State::kDone)
      ++done;
    else
      todo.emplace_back(&run, st);
  }
  std::printf(
      "suite %s: %zu runs (%zu methods x %zu tasks x %zu seeds), %d finished, %zu to run, "
      "%d at a time; output in %s\n",
      s.name.c_str(), runs.size(), s.methods.size(), s.tasks.size(), s.seeds.size(), done,
      todo.size(), s.parallel, s.out.c_str());
  if (r.count("list")) return 0;

  int failed = 0;
  if (!r.count("table")) {
    g_stop = 0;
    struct sigaction action {};
    action.sa_handler = on_suite_signal;
    sigemptyset(&action.sa_mask);
    std::map<pid_t, std::pair<const RunSpec*, std::chrono::steady_clock::time_point>> running;
    // Whatever happens below, no run is left behind: on an error every child is stopped (it
    // checkpoints) and reaped, and the signal handlers are restored.
    struct Reaper {
      decltype(running)& children;
      struct sigaction previous_int {
      }, previous_term{};
      ~Reaper() {
        for (const auto& [child, info] : children) kill(child, SIGTERM);
        for (const auto& [child, info] : children) waitpid(child, nullptr, 0);
        sigaction(SIGINT, &previous_int, nullptr);
        sigaction(SIGTERM, &previous_term, nullptr);
      }
    } reaper{running};
    sigaction(SIGINT, &action, &reaper.previous_int);
    sigaction(SIGTERM, &action, &reaper.previous_term);
    int started = 0;
    bool forwarded = false;
    size_t next = 0;
    while ((next < todo.size() && !g_stop) || !running.empty()) {
      while (!g_stop && next < todo.size() && static_cast<int>(running.size()) < s.parallel) {
        const auto& [run, st] = todo[next++];
        running[launch(*run, st)] = {run, std::chrono::steady_clock::now()};
        std::printf("[%d/%zu] %s %s %s seed %llu (log: %s/train.log)\n", ++started, todo.size(),
                    st == State::kResume ? "resume" : "start", run->method.c_str(),
                    run->task.c_str(), static_cast<unsigned long long>(run->seed),
                    run->dir.c_str());
        std::fflush(stdout);
      }
      // A stop request goes on to every run (Ctrl-C reaches them from the terminal as well; a
      // SIGTERM sent to the suite alone only this way): each checkpoints and exits.
      if (g_stop && !forwarded) {
        for (const auto& [child, info] : running) kill(child, SIGTERM);
        forwarded = true;
      }
      int status = 0;
      const pid_t pid = waitpid(-1, &status, WNOHANG);
      if (pid == 0 || (pid < 0 && errno == EINTR)) {
        usleep(100 * 1000);  // polling: a signal at any moment is seen within 0.1 s
        continue;
      }
      if (pid < 0) break;  // no children left
      const auto it = running.find(pid);
      if (it == running.end()) continue;
      const RunSpec& run = *it->second.first;
      const double minutes =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - it->second.second)
              .count() /
          60.0;
      running.erase(it);
      const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
      if (ok && run_state(run) == State::kDone) {
        ++done;
        std::ifstream in(run.dir + "/final.json");
        const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
        std::string rates;
        for (const char* split : {"seen", "new_demo", "new_map"})
          if (j.is_object() && j.contains(split) && j[split].is_object() &&
              j[split].value("success", nlohmann::json()).is_number()) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "  %s %.2f", split, j[split]["success"].get<double>());
            rates += buf;
          }
        std::printf("finished %s %s seed %llu in %.1f min:%s\n", run.method.c_str(),
                    run.task.c_str(), static_cast<unsigned long long>(run.seed), minutes,
                    rates.c_str());
      } else if (ok) {
        std::printf("stopped %s (checkpoint written; the next `itorl suite` resumes it)\n",
                    run.dir.c_str());
      } else {
        ++failed;
        std::printf("FAILED %s (exit %d): see %s/train.log\n", run.dir.c_str(),
                    WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status),
                    run.dir.c_str());
      }
      std::fflush(stdout);
    }
  }
  write_results(s, runs);
  std::printf("wrote %s/table.md, table.csv, runs.csv and plots/ (%d of %zu runs finished%s)\n",
              s.out.c_str(), done, runs.size(),
              failed ? (", " + std::to_string(failed) + " failed").c_str() : "");
  if (g_stop) std::printf("interrupted: run the same command again to continue\n");
  return failed ? 1 : 0;
}

}  // namespace itorl::tools
