#include "tools/rank_launcher.h"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "algos/process_group.h"
#include "algos/trainer.h"
#include "core/error.h"
#include "tools/commands.h"

namespace itorl::tools {

namespace {

std::atomic<int> forwarded_signal{0};
void remember_signal(int signal) { forwarded_signal.store(signal); }

std::string describe(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "was killed by signal " + std::to_string(WTERMSIG(status));
  return "stopped";
}

}  // namespace

int launch_ranks(int ranks, const std::vector<std::string>& train_args, double timeout_seconds) {
  if (ranks < 2) throw core::Error("", "ranks", "the launcher starts two or more ranks");
  const algos::StoreHost store(ranks, timeout_seconds);
  std::fprintf(stderr, "itorl: starting %d ranks (store on 127.0.0.1:%d)\n", ranks, store.port());

  // Everything the children need is prepared before fork: they only call async-signal-safe
  // functions until exec. /proc/self/exe is this very binary.
  std::vector<std::string> args = {"itorl", "train"};
  args.insert(args.end(), train_args.begin(), train_args.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::vector<std::string>> env_text(static_cast<size_t>(ranks));
  std::vector<std::vector<char*>> envp(static_cast<size_t>(ranks));
  for (int r = 0; r < ranks; ++r) {
    auto& text = env_text[static_cast<size_t>(r)];
    auto ours = [](const std::string& var) {
      for (const char* name : {"RANK=", "WORLD_SIZE=", "LOCAL_RANK=", "MASTER_ADDR=",
                               "MASTER_PORT=", "ITORL_STORE_HOSTED="})
        if (var.rfind(name, 0) == 0) return true;
      return false;
    };
    for (char** e = environ; *e; ++e)
      if (!ours(*e)) text.push_back(*e);
    text.push_back("RANK=" + std::to_string(r));
    text.push_back("LOCAL_RANK=" + std::to_string(r));
    text.push_back("WORLD_SIZE=" + std::to_string(ranks));
    text.push_back("MASTER_ADDR=127.0.0.1");
    text.push_back("MASTER_PORT=" + std::to_string(store.port()));
    text.push_back("ITORL_STORE_HOSTED=1");
    for (auto& t : text) envp[static_cast<size_t>(r)].push_back(t.data());
    envp[static_cast<size_t>(r)].push_back(nullptr);
  }

  struct sigaction action {};
  action.sa_handler = remember_signal;
  sigemptyset(&action.sa_mask);
  for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaction(s, &action, nullptr);
  // A stop that came before these handlers (`itorl train`'s own took it: one `itorl suite`
  // forwarded while this process started) is passed on as soon as the ranks exist: the suite
  // forwards a stop only once.
  if (algos::stop_requested().load()) forwarded_signal.store(SIGTERM);
  // As `itorl suite` does: the stop signals stay blocked in the child until `itorl train` has
  // its handlers, so one sent while a rank loads is not lost.
  const sigset_t block = stop_signals();
  sigset_t previous;
  const pid_t parent = getpid();
  std::vector<pid_t> pids(static_cast<size_t>(ranks), -1);
  for (int r = 0; r < ranks; ++r) {
    sigprocmask(SIG_BLOCK, &block, &previous);
    const pid_t pid = fork();
    if (pid == 0) {
      prctl(PR_SET_PDEATHSIG, SIGTERM);  // the launcher gone: stop with a checkpoint
      if (getppid() != parent) _exit(1);
      execve("/proc/self/exe", argv.data(), envp[static_cast<size_t>(r)].data());
      _exit(127);
    }
    sigprocmask(SIG_SETMASK, &previous, nullptr);
    if (pid < 0) {
      for (pid_t p : pids)
        if (p > 0) kill(p, SIGKILL);
      throw core::Error("", "ranks", "cannot start rank " + std::to_string(r) + " (fork failed)");
    }
    pids[static_cast<size_t>(r)] = pid;
  }

  int running = ranks, result = 0, signalled = 0;
  bool killing = false;  // the survivors of a failed rank get until kill_at to stop
  std::chrono::steady_clock::time_point kill_at;
  while (running > 0) {
    if (const int s = forwarded_signal.exchange(0); s != 0) {
      signalled = s;
      for (pid_t p : pids)
        if (p > 0) kill(p, SIGTERM);  // every rank stops at the same step, with a checkpoint
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid > 0) {
      for (int r = 0; r < ranks; ++r)
        if (pids[static_cast<size_t>(r)] == pid) {
          pids[static_cast<size_t>(r)] = -1;
          --running;
          const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
          if (!ok && result == 0) {
            result = 1;
            std::fprintf(stderr, "itorl: error: rank %d %s%s\n", r, describe(status).c_str(),
                         running > 0 ? "; stopping the other ranks" : "");
            for (pid_t p : pids)
              if (p > 0) kill(p, SIGTERM);
            kill_at =
                std::chrono::steady_clock::now() +
                std::chrono::milliseconds(static_cast<int64_t>(1000 * (timeout_seconds + 10)));
            killing = true;
          }
        }
      continue;
    }
    if (killing && std::chrono::steady_clock::now() > kill_at) {
      for (int r = 0; r < ranks; ++r)
        if (pids[static_cast<size_t>(r)] > 0) {
          std::fprintf(stderr, "itorl: rank %d did not stop: killed\n", r);
          kill(pids[static_cast<size_t>(r)], SIGKILL);
        }
      killing = false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (result == 0 && signalled != 0)
    std::fprintf(stderr, "itorl: every rank stopped (signal %d passed on)\n", signalled);
  return result;
}

}  // namespace itorl::tools
