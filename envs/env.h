#pragma once
// envs::Env: the environment interface, with Gymnasium's semantics. No torch here.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/demo.h"

namespace itorl::core {
class Canvas;
class Rng;
}  // namespace itorl::core

namespace itorl::envs {

/// What a learner needs to know of an env: dimensions and names, nothing of its physics.
struct EnvSpec {
  std::string name;                        ///< suite name, e.g. "maze/single/obs/coord"
  int observation_dim = 0;                 ///< S
  int action_dim = 0;                      ///< A
  int feature_dim = 0;                     ///< F, the reward feature space (maze: x, y)
  int task_param_dim = 0;                  ///< W, the task parameter ω
  std::vector<std::string> feature_names;  ///< F names
  std::vector<double> action_low;          ///< (A) per-dimension bounds; actions are clipped
  std::vector<double> action_high;         ///< (A) to [action_low, action_high]
  /// The domain's word for an episode that ended in failure (StepInfo::failed): the maze's and
  /// the table's "dead". Evaluation counts such episodes under it (the eval JSON's key, the
  /// outcome in episodes.csv). Lower-case letters, digits and '_', and none of the other
  /// outcomes ("success", "time_limit", "ended").
  std::string failure = "failed";
};

/// Checks a spec: dimensions >= 1 (W >= 0), A finite bounds with low < high, F feature names, a
/// failure word as EnvSpec::failure says; an Error names `what` (e.g. "suite
/// maze/single/obs/coord") and the field.
void validate(const EnvSpec& spec, const std::string& what);
/// True if two specs agree in every dimension, bound, feature name and failure word (not `name`).
bool same_spec(const EnvSpec& a, const EnvSpec& b);

/// train.start_noise's default (paper App. C.2's 0.1): the noise at which a domain that scales
/// its execution perturbation (envs/manip, envs/control) perturbs a training start fully.
inline constexpr double kStartNoiseUnit = 0.1;

/// One task to run: the task a demonstration defines, optionally that demonstration (envs that
/// change the world along it, such as the maze's obstacles, need it) and another start.
struct Task {
  core::TaskInfo info;               ///< map, start, goal, ω
  const core::Demo* demo = nullptr;  ///< not owned; must outlive the episode; null when recording
  std::vector<double> start;         ///< empty: info.start; else a state from Env::start_state
  int time_limit = 0;                ///< steps before truncation; 0: the env's rule
};

/// The time limit of an episode of `task`, the rule the built-in domains share: task.time_limit
/// if set, else ⌈factor · T_demo⌉ + margin with a demo, else `record_limit` (the expert records).
int episode_time_limit(const Task& task, double factor, int margin, int record_limit);

/// Why an episode ended, beyond terminated/truncated: success, failure (EnvSpec::failure names
/// it in the domain's words), or neither (a time limit, or an end the domain does not judge).
struct StepInfo {
  bool success = false;  ///< carried out the task (the maze: reached the goal)
  bool failed = false;   ///< failed it for good (the maze: hit a wall or an obstacle)
};

/// The result of one step. terminated: the episode ended inside the MDP (success or failure), so a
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
///
/// The contract every env keeps (the conformance check, tests/test_env_conformance.cpp, holds
/// every registered suite to it):
/// - reset(task, seed) is a pure function of (task, seed): the same pair gives the same episode;
/// - after reset(task, seed), replaying an episode's actions reproduces its observations exactly,
///   bit for bit (exact resume rebuilds an episode in progress this way);
/// - actions outside the spec's bounds are clipped; a non-finite action is an Error;
/// - stepping after the episode ended (terminated or truncated) is an Error;
/// - reset with task.start = start_state(demo, k, 0, rng) and no task.demo (the world as the demo
///   was recorded) starts at the demo's state k: observation k of the demo, up to float rounding.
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
  /// The state to start an episode from near step `step` of `demo`, with noise of scale `noise`
  /// drawn from `rng` (paper App. C.2: random starts on the demo's states, 0.1·N(0, 1) added):
  /// a value for Task::start, in the env's own terms (the maze: a position; a physics env: its
  /// full state). The maze adds `noise` σ to its position in world units; a domain whose state is
  /// not in such units applies its execution perturbation scaled by noise / kStartNoiseUnit, so
  /// the default train.start_noise perturbs a training start as every evaluation start is.
  /// noise 0: the demo's state itself (the conformance check holds every env to both).
  /// Empty when this env never restores states (the default: episodes start at the demo's first
  /// state); an env that does restores every demo's, or throws an Error for a demo it cannot
  /// read (its env_states missing or of another width).
  virtual std::vector<double> start_state(const core::Demo& demo, int step, double noise,
                                          core::Rng& rng) const {
    (void)demo, (void)step, (void)noise, (void)rng;
    return {};
  }
  /// A start far from the demo (paper App. "The Robustness on the Faraway States"): the demo's
  /// first state with an offset drawn uniformly from [-range, range] on each coordinate of the
  /// agent's position, from `rng`; a value for Task::start. nullopt when the draw is no state an
  /// agent can start in (the maze: outside the world or on a wall): the caller draws again and
  /// counts the skipped draw. The default: an Error, this env has no position to offset.
  virtual std::optional<std::vector<double>> offset_start(const core::Demo& demo, double range,
                                                          core::Rng& rng) const;
  /// A few words on the current episode's world for a command's output ("2 obstacles"), or "".
  virtual std::string summary() const { return ""; }
};

}  // namespace itorl::envs
