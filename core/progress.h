#pragma once
// core::Progress: a one-line progress report (count, rate, ETA) for long commands, on stderr.

#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace itorl::core {

/// Redraws "label  n/total  rate/s  ETA 43m04s  extra" at most every `interval` seconds: in
/// place on a terminal, as separate lines otherwise (logs, CI). The rate, and the ETA from it,
/// are measured over the recent half of the elapsed time (at least 5 s), so a fast first phase
/// (a training's random warm-up steps) does not make the ETA start low and climb. Not
/// thread-safe.
class Progress {
 public:
  Progress(std::string label, int64_t total, std::string unit = "it", double interval = 0.5,
           FILE* out = stderr);
  /// Counts the rate and ETA from `done` on (a resumed job that starts part-way).
  void set_start(int64_t done) {
    done_ = done;
    samples_.assign(1, {elapsed(), done});
  }
  /// The job also stops `seconds` after construction (a time budget): the ETA is the earlier of
  /// the count's and the budget's, marked "(time budget)" when the budget ends the job first.
  void set_time_limit(double seconds) { time_limit_ = seconds; }
  /// Sets the count to `done`, with an optional note appended to the line.
  void update(int64_t done, const std::string& note = "");
  /// Adds `n` to the count.
  void advance(int64_t n = 1) { update(done_ + n, note_); }
  /// Prints the final line (with the total time) once.
  void finish(const std::string& note = "");
  /// The current line, as it would be printed.
  std::string line() const;
  /// Seconds since construction.
  double elapsed() const;
  /// The count's rate over the recent half of the elapsed time (at least 5 s; everything
  /// before that), per second.
  double rate() const;
  /// Tests: seconds since construction from `now` instead of the steady clock.
  void set_clock(std::function<double()> now) { clock_ = std::move(now); }

 private:
  struct Sample {
    double t;
    int64_t count;
  };
  void record(double t);
  std::string label_, unit_, note_;
  int64_t total_, done_ = 0;
  double interval_, time_limit_ = -1;  // < 0: none
  FILE* out_;
  bool tty_, finished_ = false;
  std::chrono::steady_clock::time_point start_;
  double last_print_ = 0;
  std::vector<Sample> samples_;  // (t, count) since the start, thinned to at most 128
  std::function<double()> clock_;
};

/// "1:02:03" or "2:03" for a number of seconds.
std::string format_duration(double seconds);
/// A duration with its units, for an ETA: "42s", "43m04s", "1h48m"; "?" when unknown.
std::string format_eta(double seconds);

}  // namespace itorl::core
