#include "envs/vec_env.h"

#include "core/error.h"

namespace itorl::envs {

VecEnv::VecEnv(std::vector<std::unique_ptr<Env>> envs, uint64_t seed, int threads)
    : envs_(std::move(envs)), pool_(threads) {
  if (envs_.empty()) throw core::Error("", "envs", "a VecEnv needs at least one env");
  const core::Rng root(seed);
  for (size_t i = 0; i < envs_.size(); ++i) streams_.push_back(root.split(i));
}

Eigen::VectorXf VecEnv::reset(int i, const Task& task) {
  const auto k = static_cast<size_t>(i);
  return envs_[k]->reset(task, streams_[k].next());
}

std::vector<Eigen::VectorXf> VecEnv::reset_all(const std::vector<Task>& tasks) {
  if (tasks.size() != envs_.size())
    throw core::Error(
        "", "tasks",
        "expected " + std::to_string(envs_.size()) + " tasks, got " + std::to_string(tasks.size()));
  std::vector<Eigen::VectorXf> out(envs_.size());
  pool_.parallel_for(size(), [&](int i) {
    out[static_cast<size_t>(i)] = reset(i, tasks[static_cast<size_t>(i)]);
  });
  return out;
}

std::vector<StepResult> VecEnv::step(const core::MatrixRF& actions) {
  if (actions.rows() != size())
    throw core::Error(
        "", "actions",
        "expected " + std::to_string(size()) + " rows, got " + std::to_string(actions.rows()));
  std::vector<StepResult> out(envs_.size());
  pool_.parallel_for(size(), [&](int i) {
    out[static_cast<size_t>(i)] = envs_[static_cast<size_t>(i)]->step(actions.row(i).transpose());
  });
  return out;
}

}  // namespace itorl::envs
