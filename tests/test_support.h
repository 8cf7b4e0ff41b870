#pragma once
// Helpers shared by the tests: scratch folders and running the itorl executable.

#include <string>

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

/// The result of running a command: exit code and what it printed.
struct Run {
  int code = 0;
  std::string out;  // stdout and stderr together
};
/// Runs the built itorl executable with `args` (a shell-quoted string).
Run run_itorl(const std::string& args);
/// Number of entries in a folder.
int count_files(const std::string& dir);

}  // namespace itorl::testing
