#pragma once
// core::Progress: a one-line progress report (count, rate, ETA) for long commands, on stderr.

#include <chrono>
#include <cstdio>
#include <string>

namespace itorl::core {

/// Redraws "label  n/total  rate/s  ETA m:ss  extra" at most every `interval` seconds: in
/// place on a terminal, as separate lines otherwise (logs, CI). Not thread-safe.
class Progress {
 public:
  Progress(std::string label, int64_t total, std::string unit = "it", double interval = 0.5,
           FILE* out = stderr);
  /// Counts the rate and ETA from `done` on (a resumed job that starts part-way).
  void set_start(int64_t done) {
    start_count_ = done;
    done_ = done;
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

 private:
  std::string label_, unit_, note_;
  int64_t total_, done_ = 0, start_count_ = 0;
  double interval_, time_limit_ = -1;  // < 0: none
  FILE* out_;
  bool tty_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

/// "1:02:03" or "2:03" for a number of seconds.
std::string format_duration(double seconds);

}  // namespace itorl::core
