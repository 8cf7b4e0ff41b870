#pragma once
// Helpers shared by the tests: scratch folders and running the itorl executable.

#include <sys/resource.h>

#include <string>

#include "core/demo.h"

namespace itorl::testing {

/// A fresh empty folder under the system's temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

/// The file-size limit (RLIMIT_FSIZE, what `ulimit -f` sets) lowered to `bytes` for one scope,
/// SIGXFSZ ignored so that write(2) reports EFBIG (as itorl's main does): a failing write on
/// demand, standing in for a full disk (both are an errno from write).
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes);
  ~FileSizeLimit();
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;

 private:
  rlimit saved_{};
  void (*previous_)(int) = nullptr;
};

/// The result of running a command: exit code and what it printed.
struct Run {
  int code = 0;
  std::string out;  // stdout and stderr together
};
/// Runs the built itorl executable with `args` (a shell-quoted string).
Run run_itorl(const std::string& args);
/// run_itorl with ITORL_FAILPOINTS=`points` (core/failpoint.h) in its environment.
Run run_with_failpoints(const std::string& points, const std::string& args);
/// Number of entries in a folder.
int count_files(const std::string& dir);
/// A demo of T steps on a plane: it starts at (x0, y0) and each action (ax, ay) moves it by
/// `step` · (ax, ay); observations and features are the positions; ω has W zeros; split train.
core::Demo straight_demo(int T, float x0, float y0, float ax, float ay, float step, int W);
/// Row k of a demo's env_states, as Env::start_state returns a state.
std::vector<double> env_state(const core::Demo& demo, int k);

}  // namespace itorl::testing
