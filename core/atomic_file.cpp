#include "core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/write_all.h"

namespace itorl::core {
namespace fs = std::filesystem;

namespace {
std::atomic<unsigned> g_counter{0};
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  if (path_.empty()) throw Error("", "", "empty output path");
  fs::path parent = fs::path(path_).parent_path();
  if (parent.empty()) parent = ".";
  std::error_code ec;
  if (!fs::is_directory(parent, ec))
    throw Error(path_, "", "cannot write: folder '" + parent.string() + "' does not exist");
  if (access(parent.c_str(), W_OK) != 0)
    throw Error(path_, "", "cannot write: folder '" + parent.string() + "' is not writable");
  if (fs::is_directory(path_, ec)) throw Error(path_, "", "cannot write: it is a folder");
  temp_ = path_ + ".tmp." + std::to_string(getpid()) + "." + std::to_string(g_counter++);
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) close(fd_);
  if (!committed_) std::remove(temp_.c_str());
}

std::string write_error(int error) {
  std::string words = std::strerror(error);
  if (error == ENOSPC) words += " (the disk is full)";
  if (error == EFBIG) words += " (the file-size limit: ulimit -f)";
  if (error == EDQUOT) words += " (the disk quota)";
  return words;
}

void AtomicFile::write(const void* data, size_t size) {
  if (committed_) throw Error(path_, "", "written after commit (a bug)");
  if (fd_ < 0) {
    fd_ = open(temp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd_ < 0) throw Error(path_, "", "cannot create: " + write_error(errno));
  }
  write_all(fd_, data, size, path_);
}

void write_all(int fd, const void* data, size_t size, const std::string& path) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error(path, "", "cannot write: " + write_error(n < 0 ? errno : ENOSPC));
    p += n;
    size -= static_cast<size_t>(n);
  }
}

void AtomicFile::commit() {
  if (fd_ >= 0) {
    const int fd = fd_;
    fd_ = -1;
    // A full disk or a delayed write error can surface only here.
    const bool synced = fsync(fd) == 0;
    const int sync_error = errno;
    const bool closed = close(fd) == 0;
    if (!synced || !closed)
      throw Error(path_, "", "cannot write: " + write_error(synced ? errno : sync_error));
  }
  if (std::rename(temp_.c_str(), path_.c_str()) != 0)
    throw Error(path_, "",
                std::string("cannot rename the finished file into place: ") + std::strerror(errno));
  committed_ = true;
}

void write_file_atomic(const std::string& path, const std::string& content) {
  AtomicFile file(path);
  file.write(content);
  file.commit();
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, "", std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

ScratchFolder::ScratchFolder(const std::string& beside, const std::string& tag)
    : dir_((std::filesystem::absolute(beside).parent_path() /
            ("." + tag + ".tmp." + std::to_string(getpid())))
               .string()) {
  std::filesystem::create_directories(dir_);
}

ScratchFolder::~ScratchFolder() {
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

}  // namespace itorl::core
