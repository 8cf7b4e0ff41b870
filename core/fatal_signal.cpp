#include "core/fatal_signal.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstring>

namespace itorl::core {
namespace {

// The innermost FatalContext's text on this thread (null: none). Initial-exec TLS: reading it
// in the handler is a plain load, never __tls_get_addr's slow path (which may allocate).
__attribute__((tls_model("initial-exec"))) thread_local const char* t_context = nullptr;

// Async-signal-safe output: write(2) until done.
void say(const char* s) {
  size_t n = std::strlen(s);
  while (n > 0) {
    const ssize_t w = ::write(STDERR_FILENO, s, n);
    if (w <= 0) return;
    s += w;
    n -= static_cast<size_t>(w);
  }
}

const char* name_of(int sig) {
  switch (sig) {
    case SIGSEGV:
      return "SIGSEGV";
    case SIGBUS:
      return "SIGBUS";
    case SIGFPE:
      return "SIGFPE";
    case SIGILL:
      return "SIGILL";
    default:
      return "a fatal signal";
  }
}

void on_fatal_signal(int sig) {
  if (const char* context = t_context) {
    say("itorl: error: ");
    say(context);
    say(" (");
    say(name_of(sig));
    say(" inside the library)\n");
    ::_exit(1);
  }
  say("itorl: fatal: ");
  say(name_of(sig));
  say(": a bug in itorl or a library it calls; please report the command that caused it\n");
  // SA_RESETHAND restored the default action: the process dies of the signal as without this
  // handler (exit status 128 + signal, a core if enabled).
  ::raise(sig);
}

}  // namespace

FatalContext::FatalContext(const std::string& file, const std::string& field,
                           const std::string& what)
    : previous_(t_context) {
  if (!file.empty()) text_ += file + ": ";
  if (!field.empty()) text_ += field + ": ";
  text_ += what;
  std::atomic_signal_fence(std::memory_order_seq_cst);  // the text is whole before it is named
  t_context = text_.c_str();
}

FatalContext::~FatalContext() { t_context = previous_; }

void install_fatal_signal_report() {
  // An alternate stack for the calling thread, so that a stack overflow is reported too; never
  // freed (it stays registered until the process ends).
  static char stack[1 << 16];
  stack_t alt{};
  alt.ss_sp = stack;
  alt.ss_size = sizeof stack;
  const bool alternate = ::sigaltstack(&alt, nullptr) == 0;
  struct sigaction action {};
  action.sa_handler = on_fatal_signal;
  action.sa_flags = SA_RESETHAND | SA_NODEFER | (alternate ? SA_ONSTACK : 0);
  sigemptyset(&action.sa_mask);
  for (const int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL}) ::sigaction(sig, &action, nullptr);
}

}  // namespace itorl::core
