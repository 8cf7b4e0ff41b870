// itorl study (old name: itorl suite): runs a study (tools/study_file.h): methods × tasks × seeds,
// each an `itorl train` child process; resumable, several at a time, one study per output folder (a
// lock), stop signals forwarded so every run checkpoints; then the report (tools/study_report.h).

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <set>

#include <cxxopts.hpp>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/data_files.h"
#include "core/error.h"
#include "core/file_lock.h"
#include "core/json_text.h"
#include "experiment/run_policy.h"
#include "tools/cli_args.h"
#include "tools/commands.h"
#include "tools/study_file.h"
#include "tools/study_report.h"

namespace itorl::tools {
using namespace experiment;  // the run layer, which the command line parses and prints around
namespace fs = std::filesystem;

namespace {

volatile sig_atomic_t g_stop = 0;  // the stop signal's number, 0 while none came
void on_suite_signal(int sig) { g_stop = sig; }

// Starts `itorl train` for r, its output to r.dir/train.log; returns the child's pid.
pid_t launch(const StudyRun& r, RunState state) {
  // A new run starts clean: what a run that died before its first checkpoint left (metrics
  // rows, evaluations) would otherwise mix into this one.
  if (core::FileLock::held_by_other(r.dir + "/.train.lock"))
    throw core::Error(r.dir, "",
                      "an `itorl train` outside this study is working in this run folder (it "
                      "holds .train.lock): stop it, then run the study again");
  if (state == RunState::kNew) fs::remove_all(r.dir);
  fs::create_directories(r.dir);
  const std::string config_file = r.dir + "/suite_config.json";
  std::vector<std::string> args = {"itorl", "train", "--run", r.dir};
  if (state == RunState::kResume) {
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
  const pid_t suite_pid = getpid();
  const pid_t pid = fork();
  if (pid != 0) sigprocmask(SIG_SETMASK, &previous, nullptr);
  if (pid < 0) throw core::Error(r.dir, "", "cannot start a process (fork failed)");
  if (pid == 0) {
    // A suite that dies however it dies (SIGKILL) takes its runs with it: each gets SIGTERM
    // and checkpoints, so no orphan trains beside the next suite. (If the suite died between
    // fork and here, the parent is already gone: exit.)
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != suite_pid) _exit(1);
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

}  // namespace

namespace {

// The study file `name` names: the path itself, or for a bare name (dn_small) <name>.json,
// benchmarks/studies/<name>.json (then the old benchmarks/suites/) under the working folder,
// then in the source tree itorl was built from. An Error lists what was tried and the study files
// found there.
std::string find_study_file(const std::string& name) {
  if (fs::exists(name)) return name;
  std::vector<std::string> tried = {name};
  std::vector<fs::path> folders;
  std::error_code ignored;
  for (const fs::path& f : {fs::path("benchmarks/studies"), fs::path("benchmarks/suites"),
                            fs::path(core::source_studies_folder())}) {
    const bool known = std::any_of(folders.begin(), folders.end(), [&](const fs::path& g) {
      return fs::equivalent(f, g, ignored);  // the old folder as a link to the new one
    });
    if (!known && fs::is_directory(f, ignored)) folders.push_back(f);
  }
  if (name.find('/') == std::string::npos) {
    const std::string json =
        name.size() > 5 && name.substr(name.size() - 5) == ".json" ? name : name + ".json";
    std::vector<std::string> candidates = {json};
    for (const auto& f : folders) candidates.push_back((f / json).string());
    for (const std::string& candidate : candidates) {
      if (fs::exists(candidate)) return candidate;
      if (candidate != name) tried.push_back(candidate);
    }
  }
  std::vector<std::string> known;
  for (const auto& f : folders)
    for (const auto& e : fs::directory_iterator(f, ignored))
      if (e.path().extension() == ".json") known.push_back(e.path().stem().string());
  std::sort(known.begin(), known.end());
  known.erase(std::unique(known.begin(), known.end()), known.end());
  std::string message = "no such study file (tried ";
  for (size_t i = 0; i < tried.size(); ++i) message += (i ? ", " : "") + tried[i];
  message += ")";
  if (!known.empty()) {
    message += "; the study files known:";
    for (const auto& k : known) message += " " + k;
  }
  throw core::Error(name, "", message);
}

// The runs --methods, --tasks and --seeds select (each absent: all): a value the study does
// not have is an Error naming the option and listing what it has.
struct Selection {
  std::set<std::string> methods, tasks, seeds;  ///< seeds as written: "2"
  std::string what;  ///< "--methods track --seeds 2", empty when nothing is selected
  bool admits(const StudyRun& run) const {
    return (methods.empty() || methods.count(run.method)) &&
           (tasks.empty() || tasks.count(run.task)) &&
           (seeds.empty() || seeds.count(std::to_string(run.seed)));
  }
};

Selection select_runs(const cxxopts::ParseResult& r, const Study& s) {
  Selection out;
  const auto pick = [&](const char* option, const std::vector<std::string>& has) {
    std::set<std::string> picked;
    if (!r.count(option)) return picked;
    std::string listed;
    for (const auto& h : has) listed += (listed.empty() ? "" : ", ") + h;
    out.what += std::string(out.what.empty() ? "" : " ") + "--" + option + " ";
    const auto& values = r[option].as<std::vector<std::string>>();
    for (size_t i = 0; i < values.size(); ++i) {
      if (std::find(has.begin(), has.end(), values[i]) == has.end())
        throw core::Error("", std::string("--") + option,
                          "the study has no " + values[i] + " (it has: " + listed + ")");
      picked.insert(values[i]);
      out.what += (i ? "," : "") + values[i];
    }
    return picked;
  };
  out.methods = pick("methods", s.methods);
  out.tasks = pick("tasks", s.tasks);
  std::vector<std::string> seeds;
  for (uint64_t seed : s.seeds) seeds.push_back(std::to_string(seed));
  out.seeds = pick("seeds", seeds);
  return out;
}

}  // namespace

int command_study(const std::vector<std::string>& args) {
  cxxopts::Options options(
      "itorl study",
      "Run methods x tasks x seeds (each an `itorl train`), skipping finished runs and resuming\n"
      "interrupted ones; then write table.md, table.csv, table_steps.csv, runs.csv and "
      "plots/<task>.png.");
  options.add_options()("study", "study file (JSON)", cxxopts::value<std::string>())(
      "parallel", "runs at a time (default: the study's `parallel`)", cxxopts::value<int>())(
      "out", "output folder (default: the study's `out`, else runs/suites/<name>)",
      cxxopts::value<std::string>())("list", "print every run and its state, run nothing")(
      "table", "only (re)write the table and plots from the finished runs")(
      "methods", "run only these of the study's methods (rows: variants and sweep rows too)",
      cxxopts::value<std::vector<std::string>>())("tasks", "run only these of its tasks",
                                                  cxxopts::value<std::vector<std::string>>())(
      "seeds", "run only these of its seeds", cxxopts::value<std::vector<std::string>>())(
      "max-runs", "start at most N runs, then stop when they finish (run again for the rest)",
      cxxopts::value<int>())("h,help", "show this help");
  options.parse_positional({"study"});
  options.positional_help("STUDY.json | NAME (benchmarks/studies/NAME.json)");
  const auto r = parse_args(options, "study", args);
  if (r.count("help")) {
    std::cout << options.help() << "\n";
    return 0;
  }
  if (!r.count("study"))
    throw core::Error("", "study", "missing STUDY.json or a study's name (see itorl study --help)");
  const std::string file = find_study_file(r["study"].as<std::string>());
  Study s = read_study(file);
  if (r.count("out")) s.out = r["out"].as<std::string>();
  if (r.count("parallel")) s.parallel = r["parallel"].as<int>();
  if (s.parallel < 1) throw core::Error("", "--parallel", "must be at least 1");
  const std::vector<StudyRun> runs = expand(s, file);
  const Selection only = select_runs(r, s);
  int max_runs = std::numeric_limits<int>::max();
  if (r.count("max-runs")) {
    max_runs = r["max-runs"].as<int>();
    if (max_runs < 1) throw core::Error("", "--max-runs", "must be at least 1");
  }
  // <out>/.suite.lock, held by the suite that runs or tabulates in `out`: a second suite on the
  // same folder would restart or resume runs the first is training. --list only looks.
  const std::string lock_file = s.out + "/.suite.lock";
  std::optional<core::FileLock> lock;
  if (!r.count("list")) {
    fs::create_directories(s.out);
    lock.emplace(lock_file,
                 "another `itorl study` is working in this folder (it holds .suite.lock): wait "
                 "for it, or stop it (Ctrl-C; its runs checkpoint) and run again");
  }
  if (r.count("list") && core::FileLock::held_by_other(lock_file))
    std::printf(
        "note: another `itorl study` is working in %s: runs shown as new or resume may be "
        "training now\n",
        s.out.c_str());

  std::vector<std::pair<const StudyRun*, RunState>> todo;
  int done = 0, stale_runs = 0, selected = 0;
  for (const auto& run : runs) {
    if (!only.admits(run)) continue;
    ++selected;
    const RunState st = run_state(run);
    if (const auto diff = st == RunState::kNew ? std::vector<std::string>{} : stale(run);
        !diff.empty()) {
      ++stale_runs;
      std::printf(
          "warning: %s started with another config than %s now gives it: it keeps its own; "
          "delete the folder to rerun it\n",
          run.dir.c_str(), file.c_str());
      for (const auto& d : diff) std::printf("  %s\n", d.c_str());
    }
    if (r.count("list")) {
      const std::string progress = st == RunState::kResume ? logged_progress(run) : "";
      std::printf("%-9s %s%s\n",
                  st == RunState::kDone     ? "finished"
                  : st == RunState::kResume ? "resume"
                                            : "new",
                  run.dir.c_str(), progress.empty() ? "" : ("  (" + progress + ")").c_str());
    }
    if (st == RunState::kDone)
      ++done;
    else
      todo.emplace_back(&run, st);
  }
  const std::string selection =
      only.what.empty() ? "" : ", " + std::to_string(selected) + " selected (" + only.what + ")";
  const size_t to_start = std::min(todo.size(), static_cast<size_t>(max_runs));
  const std::string limited =
      to_start < todo.size() && !r.count("list") && !r.count("table")
          ? " (this call starts " + std::to_string(to_start) + ": --max-runs)"
          : "";
  std::printf(
      "study %s: %zu runs (%zu methods x %zu tasks x %zu seeds)%s, %d finished, %zu to run%s, "
      "%d at a time; output in %s\n",
      s.name.c_str(), runs.size(), s.methods.size(), s.tasks.size(), s.seeds.size(),
      selection.c_str(), done, todo.size(), limited.c_str(), s.parallel, s.out.c_str());
  if (r.count("list")) return 0;

  // keep_policy: each finished run's actor, exported once (runs that finished before the key
  // was set, or whose export a stop interrupted, are exported now if their checkpoint is here).
  const auto keep_policy = [&](const StudyRun& run) {
    if (!s.keep_policy) return;
    try {
      const std::string kept = keep_run_policy(run.dir);
      if (!kept.empty()) std::printf("kept the policy of %s: %s\n", run.dir.c_str(), kept.c_str());
    } catch (const std::exception& e) {  // the run itself is finished: said, not fatal
      std::printf("warning: could not keep the policy of %s: %s\n", run.dir.c_str(), e.what());
    }
    std::fflush(stdout);
  };
  int failed = 0;
  if (!r.count("table")) {
    for (const auto& run : runs)
      if (run_state(run) == RunState::kDone) keep_policy(run);
    g_stop = 0;
    struct sigaction action {};
    action.sa_handler = on_suite_signal;
    sigemptyset(&action.sa_mask);
    std::map<pid_t, std::pair<const StudyRun*, std::chrono::steady_clock::time_point>> running;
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
    // A run of `ranks` k takes k of the --parallel slots (a run wider than them runs alone).
    auto slots_of = [](const StudyRun& run) { return std::max(1, run.config.value("ranks", 1)); };
    auto used = [&] {
      int n = 0;
      for (const auto& [child, info] : running) n += slots_of(*info.first);
      return n;
    };
    while ((next < to_start && !g_stop) || !running.empty()) {
      while (!g_stop && next < to_start &&
             (running.empty() || used() + slots_of(*todo[next].first) <= s.parallel)) {
        const auto& [run, st] = todo[next++];
        const std::string progress = st == RunState::kResume ? logged_progress(*run) : "";
        running[launch(*run, st)] = {run, std::chrono::steady_clock::now()};
        std::printf("[%d/%zu] %s %s %s seed %llu %s(log: %s/train.log)\n", ++started, to_start,
                    st == RunState::kResume ? "resume" : "start", run->method.c_str(),
                    run->task.c_str(), static_cast<unsigned long long>(run->seed),
                    progress.empty() ? "" : ("(" + progress + ") ").c_str(), run->dir.c_str());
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
      const StudyRun& run = *it->second.first;
      const double minutes =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - it->second.second)
              .count() /
          60.0;
      running.erase(it);
      const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
      if (ok && run_state(run) == RunState::kDone) {
        nlohmann::json j;  // unreadable: the line goes without the rates
        try {
          j = core::read_json_file(run.dir + "/final.json");
        } catch (const core::Error&) {
        }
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
        keep_policy(run);
      } else if (ok) {
        std::printf("stopped %s (checkpoint written; the next `itorl study` resumes it)\n",
                    run.dir.c_str());
      } else if (g_stop && WIFSIGNALED(status) &&
                 sigismember(&stop_signals_set, WTERMSIG(status)) == 1) {
        // Should not happen (runs get the stop signals only once they handle them), but a
        // run killed by the stop it was sent was stopped, not failed.
        const RunState now = run_state(run);
        std::printf("stopped %s by signal %d (the next `itorl study` %s it)\n", run.dir.c_str(),
                    WTERMSIG(status),
                    now == RunState::kDone     ? "skips: it finished"
                    : now == RunState::kResume ? "resumes"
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
  const auto finished = std::count_if(runs.begin(), runs.end(), [](const StudyRun& run) {
    return run_state(run) == RunState::kDone;
  });
  if (!r.count("table") && !g_stop && to_start < todo.size()) {
    // Left: the selected runs still unfinished, a run that failed or stopped early included.
    const auto left = std::count_if(runs.begin(), runs.end(), [&](const StudyRun& run) {
      return only.admits(run) && run_state(run) != RunState::kDone;
    });
    std::printf("--max-runs %d: %zu started, %td left; run the same command again for them\n",
                max_runs, to_start, left);
  }
  std::printf(
      "wrote %s/table.md, table.csv, table_steps.csv, runs.csv and plots/ (%td of %zu runs "
      "finished%s)\n",
      s.out.c_str(), finished, runs.size(),
      failed ? (", " + std::to_string(failed) + " failed").c_str() : "");
  if (stale_runs)
    std::printf("%d run(s) kept a config the study file no longer gives (warnings above)\n",
                stale_runs);
  if (g_stop) std::printf("interrupted: run the same command again to continue\n");
  // Interrupted is non-zero too (128 + the signal, as a shell reports it), so
  // `itorl suite ... && git add ...` stops there.
  return failed ? 1 : g_stop ? 128 + g_stop : 0;
}

}  // namespace itorl::tools
