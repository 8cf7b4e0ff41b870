#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>

#include "core/thread_pool.h"

using itorl::core::ThreadPool;

TEST(ThreadPool, RunsEveryIndexOnceAndIsReusable) {
  ThreadPool pool(3);
  for (int round = 0; round < 50; ++round) {
    std::vector<std::atomic<int>> hits(97);
    pool.parallel_for(97, [&](int i) { hits[static_cast<size_t>(i)]++; });
    for (auto& h : hits) ASSERT_EQ(h.load(), 1);
  }
}

TEST(ThreadPool, RethrowsAfterAllCallsFinish) {
  ThreadPool pool(2);
  std::atomic<int> done{0};
  EXPECT_THROW(pool.parallel_for(20,
                                 [&](int i) {
                                   done++;
                                   if (i == 3) throw std::runtime_error("boom");
                                 }),
               std::runtime_error);
  EXPECT_EQ(done.load(), 20);
}

TEST(ThreadPool, OneThreadAlsoFinishesEveryCallBeforeRethrowing) {
  for (int threads : {1, 2}) {
    ThreadPool pool(threads);
    std::atomic<int> done{0};
    EXPECT_THROW(pool.parallel_for(5,
                                   [&](int i) {
                                     done++;
                                     if (i == 0) throw std::runtime_error("boom");
                                   }),
                 std::runtime_error);
    EXPECT_EQ(done.load(), 5) << threads << " threads";
  }
}
