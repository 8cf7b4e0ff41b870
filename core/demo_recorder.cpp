#include "core/demo_recorder.h"

#include "core/error.h"

namespace itorl::core {
namespace {

template <typename Vector, typename Matrix>
void stack(const std::vector<Vector>& rows, Matrix& out, const char* what) {
  const Eigen::Index width = rows.empty() ? 0 : rows.front().size();
  out.resize(static_cast<Eigen::Index>(rows.size()), width);
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].size() != width)
      throw Error("", what,
                  "row " + std::to_string(i) + " has " + std::to_string(rows[i].size()) +
                      " values, the first " + std::to_string(width));
    out.row(static_cast<Eigen::Index>(i)) =
        rows[i].transpose().template cast<typename Matrix::Scalar>();
  }
}

}  // namespace

void DemoRecorder::begin(const Eigen::VectorXf& observation, const Eigen::VectorXf& features,
                         const Eigen::VectorXd& state) {
  *this = DemoRecorder{};
  observations_.push_back(observation);
  features_.push_back(features);
  if (state.size() > 0) states_.push_back(state);
}

void DemoRecorder::step(const Eigen::VectorXf& action, double reward, bool terminated,
                        bool truncated, const Eigen::VectorXf& observation,
                        const Eigen::VectorXf& features, const Eigen::VectorXd& state) {
  if (observations_.empty()) throw Error("", "demo", "a recording step before begin()");
  actions_.push_back(action);
  rewards_.push_back(reward);
  terminations_.push_back(terminated ? 1 : 0);
  truncations_.push_back(truncated ? 1 : 0);
  observations_.push_back(observation);
  features_.push_back(features);
  if (state.size() > 0) states_.push_back(state);
}

Demo DemoRecorder::finish(const TaskInfo& task) {
  if (observations_.empty()) throw Error("", "demo", "finish() of a recording never begun");
  if (!states_.empty() && states_.size() != observations_.size())
    throw Error("", "env_states", "an env state for some steps of the recording but not all");
  Demo d;
  d.task = task;
  stack(observations_, d.observations, "observations");
  stack(features_, d.features, "features");
  stack(actions_, d.actions, "actions");
  if (!states_.empty()) stack(states_, d.env_states, "env_states");
  d.rewards = std::move(rewards_);
  d.terminations = std::move(terminations_);
  d.truncations = std::move(truncations_);
  *this = DemoRecorder{};
  return d;
}

}  // namespace itorl::core
