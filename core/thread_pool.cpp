#include "core/thread_pool.h"

#include "core/error.h"

namespace itorl::core {

ThreadPool::ThreadPool(int threads) {
  if (threads < 1) throw Error("", "threads", "must be at least 1, got " + std::to_string(threads));
  for (int i = 0; i + 1 < threads; ++i) workers_.emplace_back([this, i] { work(i); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::work(int /*worker*/) {
  uint64_t seen = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    start_.wait(lock, [&] { return stop_ || generation_ != seen; });
    if (stop_) return;
    seen = generation_;
    ++busy_;
    while (next_ < n_) {
      const int i = next_++;
      lock.unlock();
      try {
        (*job_)(i);
      } catch (...) {
        lock.lock();
        if (!error_) error_ = std::current_exception();
        lock.unlock();
      }
      lock.lock();
    }
    if (--busy_ == 0) done_.notify_all();
  }
}

void ThreadPool::parallel_for(int n, const std::function<void(int)>& fn) {
  if (n <= 0) return;
  if (workers_.empty() || n == 1) {  // same contract as below: every call runs, then rethrow
    std::exception_ptr error;
    for (int i = 0; i < n; ++i) {
      try {
        fn(i);
      } catch (...) {
        if (!error) error = std::current_exception();
      }
    }
    if (error) std::rethrow_exception(error);
    return;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  job_ = &fn;
  n_ = n;
  next_ = 0;
  error_ = nullptr;
  ++generation_;
  start_.notify_all();
  ++busy_;  // the caller works too
  while (next_ < n_) {
    const int i = next_++;
    lock.unlock();
    try {
      fn(i);
    } catch (...) {
      lock.lock();
      if (!error_) error_ = std::current_exception();
      lock.unlock();
    }
    lock.lock();
  }
  --busy_;
  done_.wait(lock, [&] { return busy_ == 0; });
  job_ = nullptr;
  n_ = 0;
  if (error_) std::rethrow_exception(error_);
}

}  // namespace itorl::core
