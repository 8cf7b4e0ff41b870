#pragma once
// Atomic file writes: every itorl writer produces its file under a temporary name in the same
// folder and renames it over the target only once the content is complete, so a crash, an
// error or Ctrl-C never leaves a half-written file behind.

#include <string>

namespace itorl::core {

/// A pending write of `path`. Write to temp_path(), then commit(); if commit() is never
/// called (an exception, an early return) the destructor removes the temporary file and the
/// target is left as it was. Not copyable; not thread-safe.
class AtomicFile {
 public:
  /// Prepares a write of `path`; fails with an Error if its folder does not exist or is not
  /// writable (checked now, so nothing is computed in vain).
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// Where to write the content: "<path>.tmp.<pid>.<n>" in the target's folder.
  const std::string& temp_path() const { return temp_; }
  /// The final name.
  const std::string& path() const { return path_; }
  /// Renames the temporary file over the target (atomic on POSIX within one file system).
  void commit();

 private:
  std::string path_;
  std::string temp_;
  bool committed_ = false;
};

/// Writes `content` to `path` atomically.
void write_file_atomic(const std::string& path, const std::string& content);

/// Reads a whole file; an Error names the file when it cannot be read.
std::string read_file(const std::string& path);

}  // namespace itorl::core
