#include "core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace itorl::core {

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long s = std::lround(seconds);
  char buffer[32];
  if (s >= 3600)
    std::snprintf(buffer, sizeof buffer, "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  else
    std::snprintf(buffer, sizeof buffer, "%ld:%02ld", s / 60, s % 60);
  return buffer;
}

Progress::Progress(std::string label, int64_t total, std::string unit, double interval, FILE* out)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      interval_(interval),
      out_(out),
      tty_(out && isatty(fileno(out))),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

double Progress::elapsed() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::string Progress::line() const {
  const double t = elapsed();
  const double rate = t > 0 ? (done_ - start_count_) / t : 0;
  char buffer[256];
  if (total_ > 0) {
    double eta = rate > 0 ? (total_ - done_) / rate : NAN;
    const bool budget = time_limit_ >= 0 && !(eta <= time_limit_ - t);
    if (budget) eta = std::max(0.0, time_limit_ - t);
    std::snprintf(buffer, sizeof buffer, "%s  %lld/%lld %s  %.1f%%  %.1f %s/s  ETA %s%s",
                  label_.c_str(), static_cast<long long>(done_), static_cast<long long>(total_),
                  unit_.c_str(), 100.0 * done_ / total_, rate, unit_.c_str(),
                  format_duration(eta).c_str(), budget ? " (time budget)" : "");
  } else {
    std::snprintf(buffer, sizeof buffer, "%s  %lld %s  %.1f %s/s", label_.c_str(),
                  static_cast<long long>(done_), unit_.c_str(), rate, unit_.c_str());
  }
  std::string out = buffer;
  if (!note_.empty()) out += "  " + note_;
  return out;
}

void Progress::update(int64_t done, const std::string& note) {
  done_ = done;
  note_ = note;
  const auto now = std::chrono::steady_clock::now();
  if (!out_ || std::chrono::duration<double>(now - last_).count() < interval_) return;
  last_ = now;
  if (tty_)
    std::fprintf(out_, "\r\033[K%s", line().c_str());
  else
    std::fprintf(out_, "%s\n", line().c_str());
  std::fflush(out_);
}

void Progress::finish(const std::string& note) {
  if (finished_) return;
  finished_ = true;
  if (!note.empty()) note_ = note;
  if (!out_) return;
  std::fprintf(out_, "%s%s  (%s)\n", tty_ ? "\r\033[K" : "", line().c_str(),
               format_duration(elapsed()).c_str());
  std::fflush(out_);
}

}  // namespace itorl::core
