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

std::string format_eta(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long s = std::lround(seconds);
  char buffer[32];
  if (s >= 3600) {
    const long m = (s + 30) / 60;  // to the nearest minute, the hour carried
    std::snprintf(buffer, sizeof buffer, "%ldh%02ldm", m / 60, m % 60);
  } else if (s >= 60)
    std::snprintf(buffer, sizeof buffer, "%ldm%02lds", s / 60, s % 60);
  else
    std::snprintf(buffer, sizeof buffer, "%lds", s);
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
      samples_{{0.0, 0}} {}

double Progress::elapsed() const {
  if (clock_) return clock_();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::record(double t) {
  if (!samples_.empty() && t - samples_.back().t < 0.1) return;
  samples_.push_back({t, done_});
  if (samples_.size() > 128) {  // every other one, the first and the last kept
    std::vector<Sample> kept;
    for (size_t i = 0; i < samples_.size(); i += 2) kept.push_back(samples_[i]);
    if (kept.back().t != samples_.back().t) kept.push_back(samples_.back());
    samples_ = std::move(kept);
  }
}

double Progress::rate() const {
  const double t = elapsed();
  const double since = std::max(0.0, t - std::max(5.0, t / 2));
  // The newest sample at or before the window's start (the first one while the window reaches
  // back to the start).
  const Sample* from = &samples_.front();
  for (const Sample& s : samples_)
    if (s.t <= since) from = &s;
  const double span = t - from->t;
  return span > 0 ? (done_ - from->count) / span : 0;
}

std::string Progress::line() const {
  const double t = elapsed();
  const double rate = this->rate();
  char buffer[256];
  if (total_ > 0) {
    double eta = rate > 0 ? (total_ - done_) / rate : NAN;
    const bool budget = time_limit_ >= 0 && !(eta <= time_limit_ - t);
    if (budget) eta = std::max(0.0, time_limit_ - t);
    std::snprintf(buffer, sizeof buffer, "%s  %lld/%lld %s  %.1f%%  %.1f %s/s  ETA %s%s",
                  label_.c_str(), static_cast<long long>(done_), static_cast<long long>(total_),
                  unit_.c_str(), 100.0 * done_ / total_, rate, unit_.c_str(),
                  format_eta(eta).c_str(), budget ? " (time budget)" : "");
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
  const double t = elapsed();
  record(t);
  if (!out_ || t - last_print_ < interval_) return;
  last_print_ = t;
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
