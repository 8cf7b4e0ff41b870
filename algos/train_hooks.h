#pragma once
// algos::TrainHook: what the training loop calls after each iteration and when it ends, as
// Stable-Baselines3's callbacks. Evaluation, checkpointing and the progress line are hooks of
// the trainer, each of which a user may replace or drop (Trainer::replace_hook); a user adds
// more with Trainer::add_hook (a logger, an early stop), and they run after the trainer's own.

#include <cstdint>

namespace itorl::algos {

/// The loop's counters as a hook sees them.
struct TrainStatus {
  int64_t env_steps = 0;          ///< after this iteration
  int64_t env_steps_before = 0;   ///< before it
  int64_t updates = 0;            ///< SAC/BC updates so far
  int64_t sitting_env_steps = 0;  ///< env steps in this sitting (since run() began)
  int64_t sitting_updates = 0;    ///< updates in this sitting
  double sitting_seconds = 0;     ///< seconds of this sitting
  double train_success = 0;       ///< finished training episodes that reached the goal
  bool stopped = false;           ///< at_end: the loop ended on a stop request
  /// at_end: the run is over (its env steps, its time budget or a hook's done()), not only this
  /// sitting (a stop request, `itorl train --minutes`)
  bool run_over = false;
};

/// True when the env-step counter crossed a multiple of `every` (> 0) in this iteration.
inline bool crossed(const TrainStatus& s, int64_t every) {
  return every > 0 && s.env_steps_before / every != s.env_steps / every;
}

class Trainer;

/// The names of the trainer's built-in hooks (Trainer::replace_hook, builtin_hook_names()).
inline constexpr const char* kEvaluationHook = "evaluation";
inline constexpr const char* kCheckpointHook = "checkpoint";
inline constexpr const char* kProgressHook = "progress";

class TrainHook {
 public:
  virtual ~TrainHook() = default;
  /// Once, when the hook is given to a trainer (Trainer::add_hook, replace_hook), before it
  /// runs: a hook that evaluates or saves the actor keeps `trainer` here (Stable-Baselines3's
  /// init_callback). The trainer outlives its run().
  virtual void attach(Trainer& trainer) { (void)trainer; }
  /// After each iteration of the loop (collect, update), in the order the hooks were added.
  virtual void after_iteration(const TrainStatus& status) { (void)status; }
  /// Asked after each iteration: true ends the run there, as reaching its budget does (final
  /// evaluation, checkpoint, and `itorl train` writes final.json).
  virtual bool done(const TrainStatus& status) {
    (void)status;
    return false;
  }
  /// Once, when the loop has ended (budget, stop request, the sitting's limit or done()), after
  /// the trainer's final evaluation and checkpoint.
  virtual void at_end(const TrainStatus& status) { (void)status; }
};

}  // namespace itorl::algos
