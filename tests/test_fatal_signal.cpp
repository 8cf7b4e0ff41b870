// core/fatal_signal.h: a fatal signal inside a FatalContext is one `itorl: error:` line naming
// the input and exit code 1; outside any, a line naming the signal and death by the signal.

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <functional>
#include <string>

#include "core/fatal_signal.h"

using itorl::core::FatalContext;

namespace {

struct Outcome {
  int status = 0;
  std::string err;  // what the child wrote to stderr
};

// Runs `body` in a child process with the report installed; its exit status and stderr.
Outcome in_child(const std::function<void()>& body) {
  Outcome o;
  int fds[2];
  if (pipe(fds) != 0) {
    ADD_FAILURE() << "pipe: " << std::strerror(errno);
    return o;
  }
  const pid_t pid = fork();
  if (pid == 0) {
    prctl(PR_SET_DUMPABLE, 0);  // the child that dies of SIGSEGV writes no core
    close(fds[0]);
    dup2(fds[1], STDERR_FILENO);
    itorl::core::install_fatal_signal_report();
    body();
    _exit(0);
  }
  close(fds[1]);
  char buffer[4096];
  ssize_t n;
  while ((n = read(fds[0], buffer, sizeof buffer)) > 0)
    o.err.append(buffer, static_cast<size_t>(n));
  close(fds[0]);
  waitpid(pid, &o.status, 0);
  return o;
}

}  // namespace

TEST(FatalSignal, ACrashInsideAContextIsOneErrorLineNamingTheInputAndExitCode1) {
  const Outcome o = in_child([] {
    const FatalContext crash("demos.h5", "episode_3/actions", "libhdf5 crashed reading this");
    raise(SIGSEGV);
  });
  ASSERT_TRUE(WIFEXITED(o.status)) << o.err;
  EXPECT_EQ(WEXITSTATUS(o.status), 1);
  EXPECT_EQ(o.err,
            "itorl: error: demos.h5: episode_3/actions: libhdf5 crashed reading this (SIGSEGV "
            "inside the library)\n");
}

TEST(FatalSignal, AnInnerContextGivesWayToTheOuterOneWhenItEnds) {
  const Outcome o = in_child([] {
    const FatalContext outer("demos.h5", "", "reading the file");
    { const FatalContext inner("demos.h5", "episode_0/rewards", "reading a dataset"); }
    raise(SIGBUS);
  });
  ASSERT_TRUE(WIFEXITED(o.status)) << o.err;
  EXPECT_EQ(WEXITSTATUS(o.status), 1);
  EXPECT_EQ(o.err, "itorl: error: demos.h5: reading the file (SIGBUS inside the library)\n");
}

TEST(FatalSignal, ACrashOutsideAnyContextSaysSoAndDiesOfTheSignal) {
  const Outcome o = in_child([] {
    { const FatalContext done("demos.h5", "", "read and closed"); }
    raise(SIGSEGV);
  });
  ASSERT_TRUE(WIFSIGNALED(o.status)) << o.err;
  EXPECT_EQ(WTERMSIG(o.status), SIGSEGV);
  EXPECT_EQ(o.err.rfind("itorl: fatal: SIGSEGV: a bug in itorl", 0), 0u) << o.err;
}
