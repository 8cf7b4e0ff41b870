// itorl suite: methods × tasks × seeds, each an `itorl train` child process; resumable, several
// at a time; then table.md / table.csv (paper Table 1 layout) and one curve plot per task.

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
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

volatile sig_atomic_t g_stop = 0;  // the stop signal's number, 0 while none came
void on_suite_signal(int sig) { g_stop = sig; }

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
  // Integers as written: nlohmann would turn -1 into 2^64 - 1 and 1.5 into 1.
  if (j.contains("seeds")) {
    if (!j["seeds"].is_array()) throw core::Error(file, "seeds", "expected a list of seeds");
    for (const auto& v : j["seeds"])
      if (!v.is_number_unsigned())
        throw core::Error(file, "seeds", "expected non-negative integers, got " + v.dump());
  }
  if (j.contains("parallel") &&
      (!j["parallel"].is_number_integer() || j["parallel"].get<int64_t>() < 1 ||
       j["parallel"].get<int64_t>() > 256))
    throw core::Error(file, "parallel",
                      "expected an integer from 1 to 256, got " + j["parallel"].dump());
  s.seeds = field<std::vector<uint64_t>>(j, file, "seeds", {});
  s.config = field<nlohmann::json>(j, file, "config", nlohmann::json::object());
  s.method_config = field<nlohmann::json>(j, file, "method_config", nlohmann::json::object());
  s.parallel = field<int>(j, file, "parallel", 1);
  if (s.methods.empty()) throw core::Error(file, "methods", "needs at least one method");
  if (s.tasks.empty()) throw core::Error(file, "tasks", "needs at least one task");
  if (s.seeds.empty()) throw core::Error(file, "seeds", "needs at least one seed");
  if (!s.config.is_object()) throw core::Error(file, "config", "expected an object");
  if (!s.method_config.is_object())
    throw core::Error(file, "method_config", "expected an object: method → config overrides");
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
  // What the suite sets per run cannot also be set by its config; plugin paths are the suite
  // file's (each run's config is written into the run's own folder).
  const fs::path base = fs::absolute(file).parent_path();
  auto check_run_config = [&](nlohmann::json& c, const std::string& where) {
    static const std::pair<const char*, const char*> per_run[] = {{"method", "methods"},
                                                                  {"seed", "seeds"}};
    for (const auto& [key, by] : per_run)
      if (c.contains(key))
        throw core::Error(file, where + "." + key,
                          std::string("set by the suite for each run: list it in `") + by + "`");
    if (c.contains("suite")) {
      if (!c["suite"].is_object()) throw core::Error(file, where + ".suite", "expected an object");
      if (c["suite"].contains("name"))
        throw core::Error(file, where + ".suite.name",
                          "set by the suite for each run: list it in `tasks`");
    }
    if (c.contains("plugins") && c["plugins"].is_array())
      for (auto& p : c["plugins"])
        if (p.is_string() && fs::path(p.get<std::string>()).is_relative())
          p = (base / p.get<std::string>()).lexically_normal().string();
  };
  check_run_config(s.config, "config");
  for (auto it = s.method_config.begin(); it != s.method_config.end(); ++it)
    check_run_config(it.value(), "method_config." + it.key());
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
  // Every run's config must load, and its networks build, before any run starts (a typo fails
  // now, not in an hour). The scratch file is this process's own, outside the output folder
  // (`--list` writes nothing there), and removed however the check ends.
  const std::string tmp =
      (fs::temp_directory_path() / ("itorl-suite-check-" + std::to_string(getpid()) + ".json"))
          .string();
  struct Cleanup {
    const std::string& path;
    ~Cleanup() {
      std::error_code ignored;
      fs::remove(path, ignored);
    }
  } cleanup{tmp};
  std::set<std::string> built;  // method|task pairs whose networks were built
  for (const auto& r : runs) {
    core::write_file_atomic(tmp, r.config.dump(2) + "\n");
    try {
      const core::Config config = load_config(tmp, {});
      // The networks, once per method and task (seeds do not change them): a demo file's
      // dimensions are known only once it is read, when the run starts.
      const nlohmann::json& v = config.values();
      if (built.insert(r.method + "|" + r.task).second &&
          v.at("demos").get<std::string>().empty()) {
        const auto suite = envs::make_suite(v.at("suite").get<envs::SuiteOptions>(), v.at("maze"));
        const envs::EnvSpec& spec = suite->spec();
        algos::check_networks(v, spec.observation_dim, spec.action_dim, spec.task_param_dim);
      }
    } catch (const core::Error& e) {
      // The error's own file (a plugin, a demo file) matters; the scratch file does not.
      const std::string what =
          e.file().empty() || e.file() == tmp ? e.message() : e.file() + ": " + e.message();
      throw core::Error(file, e.field(), "run " + r.dir + ": " + what);
    }
  }
  return runs;
}

enum class State { kDone, kResume, kNew };
State run_state(const RunSpec& r) {
  if (fs::exists(r.dir + "/final.json")) return State::kDone;
  if (fs::exists(r.dir + "/checkpoints/latest.pt")) return State::kResume;
  return State::kNew;
}

// <out>/.suite.lock, held (flock) by the suite that runs or tabulates in `out`: a second suite
// on the same folder would restart or resume runs the first is training.
class OutLock {
 public:
  // Takes the lock when `take`; otherwise only looks whether another holds it.
  OutLock(const std::string& out, bool take) {
    const std::string path = out + "/.suite.lock";
    if (take) fs::create_directories(out);
    fd_ = open(path.c_str(), take ? O_RDWR | O_CREAT | O_CLOEXEC : O_RDONLY | O_CLOEXEC, 0644);
    if (fd_ < 0) {
      if (take) throw core::Error(path, "", "cannot create the suite's lock file");
      return;  // no suite ever ran here
    }
    if (flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      if (errno != EWOULDBLOCK)
        throw core::Error(path, "", std::string("cannot lock: ") + std::strerror(errno));
      held_by_other_ = true;
    }
    if (!take) flock(fd_, LOCK_UN);
    if (take && held_by_other_)
      throw core::Error(out, "",
                        "another `itorl suite` is working in this folder (it holds .suite.lock): "
                        "wait for it, or stop it (Ctrl-C; its runs checkpoint) and run again");
  }
  ~OutLock() {
    if (fd_ >= 0) close(fd_);
  }
  OutLock(const OutLock&) = delete;
  OutLock& operator=(const OutLock&) = delete;
  bool held_by_other() const { return held_by_other_; }

 private:
  int fd_ = -1;
  bool held_by_other_ = false;
};

// Whether a started run's own suite_config.json differs from what the suite file now gives it
// (the file was edited after the run started: the run keeps its config).
bool stale(const RunSpec& r) {
  std::ifstream in(r.dir + "/suite_config.json");
  if (!in) return false;
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  return !j.is_discarded() && j != r.config;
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
  // The stop signals stay blocked from before the fork until `itorl train` has its handlers
  // (it unblocks them then): a Ctrl-C while the child starts (loading libtorch takes a while)
  // waits for it instead of killing it without a checkpoint, or being swallowed by the
  // suite's own handler between fork and exec.
  const sigset_t block = stop_signals();
  sigset_t previous;
  sigprocmask(SIG_BLOCK, &block, &previous);
  const pid_t pid = fork();
  if (pid != 0) sigprocmask(SIG_SETMASK, &previous, nullptr);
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
        // The runs the table has: an unfinished seed would cut every seed's curve short
        // (mean_curve keeps the range all of them cover).
        if (r.task != task || r.method != method || run_state(r) != State::kDone ||
            !fs::exists(r.dir + "/metrics.csv"))
          continue;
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
  const OutLock lock(s.out, !r.count("list"));
  if (lock.held_by_other())
    std::printf(
        "note: another `itorl suite` is working in %s: runs shown as new or resume may be "
        "training now\n",
        s.out.c_str());

  std::vector<std::pair<const RunSpec*, State>> todo;
  int done = 0, stale_runs = 0;
  for (const auto& run : runs) {
    const State st = run_state(run);
    if (st != State::kNew && stale(run)) {
      ++stale_runs;
      std::printf(
          "warning: %s started with another config than %s now gives it "
          "(its suite_config.json): it keeps its own; delete the folder to rerun it\n",
          run.dir.c_str(), file.c_str());
    }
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
      }, previous_term{}, previous_hup{};
      ~Reaper() {
        for (const auto& [child, info] : children) kill(child, SIGTERM);
        for (const auto& [child, info] : children) waitpid(child, nullptr, 0);
        sigaction(SIGINT, &previous_int, nullptr);
        sigaction(SIGTERM, &previous_term, nullptr);
        sigaction(SIGHUP, &previous_hup, nullptr);
      }
    } reaper{running};
    sigaction(SIGINT, &action, &reaper.previous_int);
    sigaction(SIGTERM, &action, &reaper.previous_term);
    // A hang-up (the terminal closed) stops the runs with a checkpoint too, unless the suite was
    // started to ignore it (nohup), which its runs then inherit.
    sigaction(SIGHUP, nullptr, &reaper.previous_hup);
    if (reaper.previous_hup.sa_handler != SIG_IGN) sigaction(SIGHUP, &action, nullptr);
    const sigset_t stop_signals_set = stop_signals();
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
      } else if (g_stop && WIFSIGNALED(status) &&
                 sigismember(&stop_signals_set, WTERMSIG(status)) == 1) {
        // Should not happen (runs get the stop signals only once they handle them), but a
        // run killed by the stop it was sent was stopped, not failed.
        const State now = run_state(run);
        std::printf("stopped %s by signal %d (the next `itorl suite` %s it)\n", run.dir.c_str(),
                    WTERMSIG(status),
                    now == State::kDone     ? "skips: it finished"
                    : now == State::kResume ? "resumes"
                                            : "restarts");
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
  if (stale_runs)
    std::printf("%d run(s) kept a config the suite file no longer gives (warnings above)\n",
                stale_runs);
  if (g_stop) std::printf("interrupted: run the same command again to continue\n");
  // Interrupted is non-zero too (128 + the signal, as a shell reports it), so
  // `itorl suite ... && git add ...` stops there.
  return failed ? 1 : g_stop ? 128 + g_stop : 0;
}

}  // namespace itorl::tools
