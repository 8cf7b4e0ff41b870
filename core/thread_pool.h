#pragma once
// core::ThreadPool: a fixed set of worker threads for data-parallel loops (env stepping).

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace itorl::core {

/// Runs parallel_for loops on `threads` workers (the caller's thread counts as one of them).
/// One parallel_for at a time: the pool is not re-entrant and not shared between callers.
class ThreadPool {
 public:
  /// A pool of `threads` >= 1 (1: everything runs on the caller's thread).
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }
  /// Calls fn(i) for i in [0, n), spread over the threads; returns when all are done.
  /// The first exception thrown by fn is rethrown here after every call has finished.
  void parallel_for(int n, const std::function<void(int)>& fn);

 private:
  void work(int worker);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_, done_;
  const std::function<void(int)>* job_ = nullptr;
  int n_ = 0;
  int next_ = 0;
  int busy_ = 0;
  uint64_t generation_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace itorl::core
