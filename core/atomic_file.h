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

  /// Where to write the content: "<path>.tmp.<pid>.<n>" in the target's folder (for writers
  /// that open files themselves: HDF5, cairo).
  const std::string& temp_path() const { return temp_; }
  /// The final name.
  const std::string& path() const { return path_; }
  /// Appends `size` bytes to the temporary file (created at the first call). Every failure is
  /// an Error naming path() and the cause: a full disk (ENOSPC), the file-size limit (EFBIG,
  /// `ulimit -f`), a quota, an I/O error.
  void write(const void* data, size_t size);
  void write(const std::string& data) { write(data.data(), data.size()); }
  /// Flushes what write() wrote to the disk (fsync), then renames the temporary file over the
  /// target (atomic on POSIX within one file system). A failure leaves the target as it was.
  void commit();

 private:
  std::string path_;
  std::string temp_;
  int fd_ = -1;  // the temporary file while write() has it open
  bool committed_ = false;
};

/// The words for an errno of a failed write, with what it usually means ("No space left on
/// device (the disk is full)").
std::string write_error(int error);

/// Writes `content` to `path` atomically.
void write_file_atomic(const std::string& path, const std::string& content);

/// Reads a whole file; an Error names the file when it cannot be read.
std::string read_file(const std::string& path);

/// A folder for a command's intermediate files (the panels of a picture, the SVGs of a page),
/// made beside `beside` (in its folder) as ".<tag>.tmp.<pid>" and removed with this object.
class ScratchFolder {
 public:
  ScratchFolder(const std::string& beside, const std::string& tag);
  ~ScratchFolder();
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
  const std::string& dir() const { return dir_; }
  std::string file(const std::string& name) const { return dir_ + "/" + name; }

 private:
  std::string dir_;
};

}  // namespace itorl::core
