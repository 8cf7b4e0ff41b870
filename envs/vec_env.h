#pragma once
// envs::VecEnv: N envs stepped together on a thread pool.

#include <memory>
#include <vector>

#include "core/demo.h"
#include "core/rng.h"
#include "core/thread_pool.h"
#include "envs/env.h"

namespace itorl::envs {

/// N envs, each with its own Rng stream (`rng.split(i)` of the seed given), stepped in
/// parallel on `threads` threads. Each env only ever runs on one thread at a time and uses
/// only its own state and stream, so the results are identical to stepping them one by one,
/// whatever the thread count. Not thread-safe itself.
class VecEnv {
 public:
  VecEnv(std::vector<std::unique_ptr<Env>> envs, uint64_t seed, int threads = 1);

  int size() const { return static_cast<int>(envs_.size()); }
  Env& env(int i) { return *envs_[static_cast<size_t>(i)]; }
  const EnvSpec& spec() const { return envs_.front()->spec(); }

  /// Resets env i to `task` with the next seed of its stream.
  Eigen::VectorXf reset(int i, const Task& task);
  /// Resets every env, env i to tasks[i] (in parallel).
  std::vector<Eigen::VectorXf> reset_all(const std::vector<Task>& tasks);
  /// Steps env i with row i of `actions` (N, A), in parallel.
  std::vector<StepResult> step(const core::MatrixRF& actions);

 private:
  std::vector<std::unique_ptr<Env>> envs_;
  std::vector<core::Rng> streams_;
  core::ThreadPool pool_;
};

}  // namespace itorl::envs
