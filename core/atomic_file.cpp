#include "core/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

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
  if (!committed_) std::remove(temp_.c_str());
}

void AtomicFile::commit() {
  if (std::rename(temp_.c_str(), path_.c_str()) != 0)
    throw Error(path_, "",
                std::string("cannot rename the finished file into place: ") + std::strerror(errno));
  committed_ = true;
}

void write_file_atomic(const std::string& path, const std::string& content) {
  AtomicFile file(path);
  {
    std::ofstream out(file.temp_path(), std::ios::binary);
    out << content;
    out.flush();
    if (!out) throw Error(path, "", "write failed");
  }
  file.commit();
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, "", std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

}  // namespace itorl::core
