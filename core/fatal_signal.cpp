#include "core/fatal_signal.h"

#include <signal.h>
#include <unistd.h>

#include <cstring>
#include <vector>

namespace itorl::core {
namespace {

constexpr size_t kContextBytes = 2048;
thread_local char t_context[kContextBytes];
thread_local bool t_has_context = false;

void set_context(const std::string& text) {
  const size_t n = std::min(text.size(), kContextBytes - 1);
  std::memcpy(t_context, text.data(), n);
  t_context[n] = '\0';
  t_has_context = true;
}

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

const char* name_of(int signal) {
  switch (signal) {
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

void on_fatal_signal(int signal) {
  if (t_has_context) {
    say("itorl: error: ");
    say(t_context);
    say(" (");
    say(name_of(signal));
    say(" inside the library)\n");
    ::_exit(1);
  }
  say("itorl: fatal: ");
  say(name_of(signal));
  say(": a bug in itorl or a library it calls; please report the command that caused it\n");
  // SA_RESETHAND restored the default action: dying of the signal as without this handler.
  ::raise(signal);
}

}  // namespace

FatalContext::FatalContext(const std::string& file, const std::string& field,
                           const std::string& what)
    : had_previous_(t_has_context) {
  if (had_previous_) previous_ = t_context;
  std::string text;
  if (!file.empty()) text += file + ": ";
  if (!field.empty()) text += field + ": ";
  set_context(text + what);
}

FatalContext::~FatalContext() {
  if (had_previous_)
    set_context(previous_);
  else
    t_has_context = false;
}

void install_fatal_signal_report() {
  // An alternate stack, so that a stack overflow can still be reported (this thread's).
  static std::vector<char> stack(1 << 16);
  stack_t alt{};
  alt.ss_sp = stack.data();
  alt.ss_size = stack.size();
  ::sigaltstack(&alt, nullptr);
  struct sigaction action {};
  action.sa_handler = on_fatal_signal;
  action.sa_flags = SA_ONSTACK | SA_RESETHAND | SA_NODEFER;
  sigemptyset(&action.sa_mask);
  for (const int signal : {SIGSEGV, SIGBUS, SIGFPE, SIGILL}) ::sigaction(signal, &action, nullptr);
}

}  // namespace itorl::core
