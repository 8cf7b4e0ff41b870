#pragma once
// A fatal signal (SIGSEGV, SIGBUS, SIGFPE, SIGILL) reported as one line rather than a bare
// "Segmentation fault". Where the crash happened inside a library reading a damaged input (a
// FatalContext in scope: libhdf5 reading a demo file), the line is the usual
// `itorl: error: <file>: <field>: <what>` and the exit code 1; anywhere else it says the
// signal, and the process dies of it as it would have (exit 128 + signal, a core if enabled).

#include <string>

namespace itorl::core {

/// Names the input the current thread is reading, for the scope of a call into a library that
/// may crash on damaged input; the enclosing context is in force again when it goes. It builds
/// its text once and points a thread-local at it; without install_fatal_signal_report() nothing
/// reads it.
class FatalContext {
 public:
  FatalContext(const std::string& file, const std::string& field, const std::string& what);
  ~FatalContext();
  FatalContext(const FatalContext&) = delete;
  FatalContext& operator=(const FatalContext&) = delete;

 private:
  std::string text_;  // "<file>: <field>: <what>", what the report prints
  const char* previous_;
};

/// Installs the report for SIGSEGV, SIGBUS, SIGFPE and SIGILL (on an alternate stack for the
/// calling thread). A program's main() calls it once; the library never does (a fuzzer or a
/// test harness keeps its own handlers).
void install_fatal_signal_report();

}  // namespace itorl::core
