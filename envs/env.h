#pragma once
// envs::Env: the environment interface, with Gymnasium's semantics. No torch here.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/demo.h"

namespace itorl::core {
class Canvas;
}

namespace itorl::envs {

/// What a learner needs to know of an env: dimensions and names, nothing of its physics.
struct EnvSpec {
  std::string name;                        ///< suite name, e.g. "maze/single/obs/coord"
  int observation_dim = 0;                 ///< S
  int action_dim = 0;                      ///< A
  int feature_dim = 0;                     ///< F, the reward feature space (maze: x, y)
  int task_param_dim = 0;                  ///< W, the task parameter ω
  std::vector<std::string> feature_names;  ///< F names
  double action_low = -1.0;                ///< actions are clipped to [action_low, action_high]
  double action_high = 1.0;
};

/// One task to run: the task a demonstration defines, optionally that demonstration (envs that
/// change the world along it, such as the maze's obstacles, need it) and another start.
struct Task {
  core::TaskInfo info;               ///< map, start, goal, ω
  const core::Demo* demo = nullptr;  ///< not owned; must outlive the episode; null when recording
  std::vector<double> start;         ///< empty: info.start
  int time_limit = 0;                ///< steps before truncation; 0: the env's rule
};

/// Why an episode ended, beyond terminated/truncated.
struct StepInfo {
  bool success = false;  ///< reached the goal
  bool dead = false;     ///< crashed (maze: hit a wall or an obstacle)
};

/// The result of one step. terminated: the episode ended inside the MDP (success or death), so a
/// value target does not bootstrap; truncated: the time limit, so it does.
struct StepResult {
  Eigen::VectorXf observation;  ///< (S)
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
  StepInfo info;
};

/// An environment. An env's immutable description (a maze layout) is kept apart from its mutable
/// state; an Env object is one simulation and is not thread-safe (VecEnv runs one per thread).
class Env {
 public:
  virtual ~Env() = default;
  /// Dimensions and names.
  virtual const EnvSpec& spec() const = 0;
  /// Starts an episode of `task`; `seed` draws everything random in it (obstacles).
  virtual Eigen::VectorXf reset(const Task& task, uint64_t seed) = 0;
  /// Applies `action` (A, clipped to the action range). An Error if the episode has ended.
  virtual StepResult step(const Eigen::Ref<const Eigen::VectorXf>& action) = 0;
  /// The current point in the reward feature space (F).
  virtual Eigen::VectorXf features() const = 0;
  /// ω of the current task (W).
  virtual const std::vector<float>& task_param() const = 0;
  /// Steps taken in the current episode.
  virtual int steps() const = 0;
  /// Draws the current state (world, agent, its view).
  virtual void render(core::Canvas& canvas) const = 0;
};

}  // namespace itorl::envs
