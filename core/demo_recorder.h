#pragma once
// core::DemoRecorder: a demonstration assembled step by step as an expert acts, so that every
// domain's expert loop records the same fields the same way (observations and features include
// the final step; env_states only when the env gives its states).

#include <vector>

#include "core/demo.h"

namespace itorl::core {

class DemoRecorder {
 public:
  /// The episode's first observation, its features and (optional, all or none) its env state.
  void begin(const Eigen::VectorXf& observation, const Eigen::VectorXf& features,
             const Eigen::VectorXd& state = {});
  /// One step: the action taken, what it gave, and the state it led to.
  void step(const Eigen::VectorXf& action, double reward, bool terminated, bool truncated,
            const Eigen::VectorXf& observation, const Eigen::VectorXf& features,
            const Eigen::VectorXd& state = {});
  /// Steps recorded.
  int length() const { return static_cast<int>(actions_.size()); }
  /// The demo of `task`; the recorder is empty afterwards. An Error if nothing was begun or the
  /// rows' widths (or the presence of states) changed along the episode.
  Demo finish(const TaskInfo& task);

 private:
  std::vector<Eigen::VectorXf> observations_, features_, actions_;
  std::vector<Eigen::VectorXd> states_;
  std::vector<double> rewards_;
  std::vector<uint8_t> terminations_, truncations_;
};

}  // namespace itorl::core
