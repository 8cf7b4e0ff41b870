// itorl: the command line (tools/commands.h). Whatever goes wrong ends as one line
// `itorl: error: <file>: <field>: <what>` and exit code 1, never an abort; a crash inside
// libhdf5 on a damaged demo file too (core/fatal_signal.h).

#include <c10/util/Exception.h>

#include <csignal>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <new>
#include <string>

#include "core/allocator.h"
#include "core/error.h"
#include "core/failpoint.h"
#include "core/fatal_signal.h"
#include "experiment/services.h"
#include "tools/commands.h"

namespace {

// torch's message without its C++ backtrace: its first line.
std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

}  // namespace

int main(int argc, char** argv) {
  itorl::core::keep_freed_memory();  // before the first allocation of a training
  // Past the file-size limit (ulimit -f) write(2) then fails with EFBIG, which the writers
  // report, instead of the signal killing the process mid-checkpoint.
  std::signal(SIGXFSZ, SIG_IGN);
  // A crash inside a library reading a damaged file ends as an `itorl: error:` line naming it.
  itorl::core::install_fatal_signal_report();
  // One line at a time into log files too (a suite's train.log): what a killed process said
  // before it died is on disk.
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  try {
    itorl::core::check_failpoints();     // a test's fault injection that does not parse
    itorl::experiment::wire_services();  // control/pusher's trained expert, for every command
    return itorl::tools::run_cli(argc, argv);
  } catch (const itorl::core::Error& e) {
    std::fprintf(stderr, "itorl: error: %s\n", e.what());
  } catch (const std::filesystem::filesystem_error& e) {
    const std::string path = e.path1().empty() ? std::string() : e.path1().string() + ": ";
    std::fprintf(stderr, "itorl: error: %s%s\n", path.c_str(), e.code().message().c_str());
  } catch (const c10::Error& e) {
    std::fprintf(stderr, "itorl: error: torch: %s\n",
                 first_line(e.what_without_backtrace()).c_str());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "itorl: error: out of memory\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "itorl: error: %s\n", first_line(e.what()).c_str());
  } catch (...) {
    std::fprintf(stderr, "itorl: error: an unknown exception\n");
  }
  return 1;
}
