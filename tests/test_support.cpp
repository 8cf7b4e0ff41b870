#include "tests/test_support.h"

#include <sys/wait.h>

#include <array>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace itorl::testing {
namespace fs = std::filesystem;

TempDir::TempDir() {
  std::string pattern = (fs::temp_directory_path() / "itorl_test_XXXXXX").string();
  if (!mkdtemp(pattern.data())) std::abort();
  path_ = pattern;
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

FileSizeLimit::FileSizeLimit(rlim_t bytes) {
  getrlimit(RLIMIT_FSIZE, &saved_);
  previous_ = std::signal(SIGXFSZ, SIG_IGN);
  rlimit limit = saved_;
  limit.rlim_cur = bytes;
  setrlimit(RLIMIT_FSIZE, &limit);
}

FileSizeLimit::~FileSizeLimit() {
  setrlimit(RLIMIT_FSIZE, &saved_);
  std::signal(SIGXFSZ, previous_);
}

Run run_itorl(const std::string& args) {
  Run run;
#ifdef ITORL_EXE
  const std::string command = std::string(ITORL_EXE) + " " + args + " 2>&1";
#else  // a torch-free build has no command line
  const std::string command = "echo 'itorl: not built (ITORL_WITH_TORCH OFF)'; false";
  (void)args;
#endif
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return {-1, "popen failed"};
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) run.out.append(buffer.data(), n);
  const int status = pclose(pipe);
  run.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

Run run_with_failpoints(const std::string& points, const std::string& args) {
  setenv("ITORL_FAILPOINTS", points.c_str(), 1);
  Run r = run_itorl(args);
  unsetenv("ITORL_FAILPOINTS");
  return r;
}

int count_files(const std::string& dir) {
  int n = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir)) ++n;
  return n;
}

std::vector<double> env_state(const core::Demo& demo, int k) {
  const auto r = demo.env_states.row(k);
  return std::vector<double>(r.data(), r.data() + r.size());
}

core::Demo straight_demo(int T, float x0, float y0, float ax, float ay, float step, int W) {
  core::Demo d;
  d.task.start = {x0, y0};
  d.task.goal = {x0 + T * step * ax, y0 + T * step * ay};
  d.task.task_param.assign(static_cast<size_t>(W), 0.0f);
  d.actions.resize(T, 2);
  d.actions.col(0).setConstant(ax);
  d.actions.col(1).setConstant(ay);
  d.observations.resize(T + 1, 2);
  for (int k = 0; k <= T; ++k) d.observations.row(k) << x0 + k * step * ax, y0 + k * step * ay;
  d.features = d.observations;
  d.rewards.assign(static_cast<size_t>(T), 0.0);
  d.terminations.assign(static_cast<size_t>(T), 0);
  d.truncations.assign(static_cast<size_t>(T), 0);
  return d;
}

}  // namespace itorl::testing
