#pragma once
// algos::Trainer: the DAAC training loop (paper Alg. 2): collect with R_Itor (algos::Collector),
// store per demo, update with SAC (or BC); evaluation with its metrics.csv row, checkpoints and
// the live progress line are hooks the loop calls (algos::TrainHook). Resumable exactly: a
// checkpoint (algos/checkpoint.h) holds everything a run needs to continue.

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "algos/checkpoint.h"
#include "algos/evaluator.h"
#include "algos/imitator_reward.h"
#include "algos/replay.h"
#include "algos/run_networks.h"
#include "algos/sac.h"
#include "algos/train_hooks.h"
#include "core/demo.h"

namespace itorl::core {
class EventWriter;
}
namespace itorl::models {
class Actor;
}

namespace itorl::algos {

struct TrainOptions {
  int64_t env_steps = 200000;        ///< total env steps
  int envs = 8;                      ///< envs collecting side by side
  int updates_per_collect = 1;       ///< SAC updates after each collection of `envs` steps
  int64_t warmup_steps = 2000;       ///< uniform random actions before the first update
  int64_t eval_every = 10000;        ///< env steps between evaluations (0: only at the end)
  int64_t checkpoint_every = 50000;  ///< env steps between checkpoints (0: only at the end)
  double start_noise = 0.1;          ///< σ of the noise on the random start (paper App. C.2)
  double max_minutes = 0;  ///< stop (checkpoint, evaluation) after this much training time in
                           ///< all, resumed sittings included; 0: off
  /// Where training episodes start: "demo_states", a random state of a random training demo
  /// (paper App. C.2); "env", an episode the env draws from its seed with no demo (Gymnasium's
  /// reset: plain RL, method sac; only envs that draw their own tasks accept it).
  std::string starts = "demo_states";
  /// TensorBoard event files in run_dir/tb/ (core::EventWriter): every metrics.csv column,
  /// the evaluation's returns, the resolved config as text, and what an EvaluationHook adds.
  bool tensorboard = true;
  /// Keeps the best policy so far in run_dir/best/ (a policy folder, as `itorl export` writes):
  /// "" (off), or the split whose success decides ("seen", "new_demo", "new_map"; ties go to the
  /// higher return, then the earlier). Rewritten after each evaluation that beats it; a run
  /// started afresh starts it afresh, a resumed one keeps it. Choosing by a split and then
  /// reporting that split's success is optimistic: report the latest, or another split.
  std::string keep_best;
  /// A time-out ends the episode for the critic too: the transition into it is stored as
  /// terminal, nothing bootstrapped past it (the public reference's choice). false: bootstrapped,
  /// as the time left is in no state (time limits for time-unaware agents, Pardo et al. 2018).
  bool timeout_terminal = false;
  /// The share of training episodes whose demo is drawn in proportion to its failure rate over
  /// its last `failure_window` episodes on this rank (a demo not yet tried counts as failing);
  /// the rest uniformly. 0: uniform (the paper); the public reference's 0.9 and 100.
  double failure_weighted = 0;
  int failure_window = 100;

  /// The valid interval of each numeric field (core::Config::set_ranges' form: "[lo, hi]",
  /// "(lo, hi]"), beside its default: what the config accepts for this section.
  static nlohmann::json ranges() {
    return {{"env_steps", "[1, 1e12]"},          {"envs", "[1, 4096]"},
            {"updates_per_collect", "[1, 1e6]"}, {"warmup_steps", "[0, 1e12]"},
            {"eval_every", "[0, 1e12]"},         {"checkpoint_every", "[0, 1e12]"},
            {"start_noise", "[0, 100]"},         {"max_minutes", "[0, 1e8]"},
            {"failure_weighted", "[0, 1]"},      {"failure_window", "[1, 1e6]"}};
  }
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(TrainOptions, env_steps, envs, updates_per_collect,
                                                warmup_steps, eval_every, checkpoint_every,
                                                start_noise, max_minutes, starts, tensorboard,
                                                keep_best, timeout_terminal, failure_weighted,
                                                failure_window)

/// Called between an update's compute_gradients() and apply_gradients().
using GradientHook = std::function<void(Algorithm& algorithm)>;

/// Set from a signal handler: the trainer checkpoints and returns at the next step.
std::atomic<bool>& stop_requested();

class ProcessGroup;

/// What an EvaluationHook is shown, on rank 0, right after an evaluation and its metrics row.
struct EvaluationView {
  int64_t env_steps = 0;
  const nlohmann::json& eval;  ///< the evaluation (eval/<env_steps>.json)
  models::Actor& actor;        ///< the actor as it is now
  core::EventWriter* events;   ///< the run's event stream; null with train.tensorboard off
};
using EvaluationHook = std::function<void(const EvaluationView&)>;

/// The TensorBoard tag of a metrics.csv column: success_<split> → eval/<split>, <x>_loss →
/// loss/<x>, env_steps_per_s and updates_per_s → speed/..., train_success → train/success,
/// updates, episodes and elapsed_s → train/..., the algorithm's other statistics →
/// <algorithm>/<name> (sac/alpha, sac/entropy, sac/q). env_steps is the step, not a tag.
std::string tensorboard_tag(const std::string& column, const std::string& algorithm);

/// Trains one run. `config` is the resolved configuration (written to run_dir/config.json);
/// the demos are the run's demo set. Not thread-safe; uses `threads` from the config.
///
/// Data-parallel (`group` given, its size the config's `ranks`): this process is one rank of a
/// synchronous SAC or BC. It runs its share of train.envs (seeds differ by rank) with its own
/// replay, samples its share of sac.batch_size, and every update's gradients are summed over
/// the ranks (each weighted by its share of the batch: the mean over the global batch) in one
/// all-reduce before every rank applies the same step. Parameters are broadcast from rank 0 at
/// start and at resume. Env steps count over all ranks. Rank 0 writes metrics.csv and eval/
/// and prints progress; evaluation episodes are split over the ranks and their sums gathered.
/// A checkpoint is one file per rank, committed as a set (checkpoint()).
class Trainer {
 public:
  Trainer(const nlohmann::json& config, std::shared_ptr<const core::DemoSet> demos,
          std::string run_dir, std::shared_ptr<ProcessGroup> group = nullptr);
  ~Trainer();
  /// Continues from run_dir/checkpoints/latest.pt; an Error naming the file if it is missing,
  /// truncated or does not match this configuration.
  void resume();
  /// Limits this sitting to `minutes` of training (train.max_minutes still bounds the run).
  void limit_sitting(double minutes);
  /// True when the last run() ended the run: train.env_steps or train.max_minutes reached (not
  /// a stop request, not the sitting's limit).
  bool finished() const;
  /// After resume(): true when rank 0's checkpoint is already at the run's end (train.env_steps
  /// or train.max_minutes reached) and rank 0's `finished_file` says the run was finished there
  /// (its final.json is of this checkpoint's env steps). Such a run has nothing to train or
  /// evaluate: run() would only log its final evaluation again. Collective with ranks: every
  /// rank calls it, and rank 0 decides.
  bool finished_already(bool finished_file);
  /// Training seconds so far, over all sittings.
  double elapsed_seconds() const;
  /// Runs to train.env_steps (or a stop request, or max_minutes); returns the final evaluation.
  nlohmann::json run();

  int64_t env_steps() const;
  /// Writes run_dir/checkpoints/latest.pt atomically. With ranks: every rank > 0 first writes
  /// checkpoints/rank<r>-<generation>.pt, then rank 0 writes latest.pt naming the generation
  /// (the set's commit point), then the previous generation's files go.
  void checkpoint();
  /// This process's rank and the number of ranks (0 and 1 without a group).
  int rank() const;
  int ranks() const;
  /// The actor's and the critic's parameter counts.
  std::pair<int64_t, int64_t> parameter_counts() const;
  /// Adds a hook the loop calls after its own (evaluation, checkpoint, progress) in each
  /// iteration and at the end; it is attached (TrainHook::attach) first.
  void add_hook(std::shared_ptr<TrainHook> hook);
  /// The trainer's own hooks, in the order they run before the added ones:
  /// - kEvaluationHook ("evaluation"): every train.eval_every env steps and at the end (if that
  ///   step was not evaluated): the evaluation (every rank's episodes), eval/<env_steps>.json,
  ///   the metrics.csv row and the event stream's scalars, best/ (train.keep_best), then the
  ///   on_evaluation() function. run() returns its last evaluation;
  /// - kCheckpointHook ("checkpoint"): every train.checkpoint_every env steps and at the end;
  /// - kProgressHook ("progress"): the live progress line (rank 0 only: a replacement runs on
  ///   rank 0, and on the other ranks is attached but never called).
  static const std::vector<std::string>& builtin_hook_names();
  /// An Error (field "hooks") unless `name` is one of builtin_hook_names().
  static void check_builtin_hook(const std::string& name);
  /// Replaces the built-in hook `name` with `hook` (attached first), or drops it when `hook` is
  /// null: the loop then runs `hook` in its place. An Error for a name not in
  /// builtin_hook_names(). With ranks, every rank must replace the same hooks (the evaluation
  /// and the checkpoint are collective). Without the evaluation run() returns {} and nothing
  /// writes eval/ or metrics.csv; without the checkpoint there is nothing to resume from.
  void replace_hook(const std::string& name, std::shared_ptr<TrainHook> hook);

  /// The actor being trained, for a hook that evaluates or saves it.
  models::Actor& actor();
  /// The run's demos.
  const core::DemoSet& demos() const;
  const std::string& run_dir() const;
  /// Evaluates the actor as it is now, as the built-in evaluation does (algos::evaluate with the
  /// config's eval options; every rank's episodes gathered, so with ranks every rank calls it),
  /// and returns algos::to_json's summary. Writes nothing.
  nlohmann::json evaluate();
  /// Sets the function each update calls between computing the gradients and applying them
  /// (data-parallel training all-reduces them there). Not set: nothing runs between.
  void set_gradient_hook(GradientHook hook);
  /// Sets the function rank 0 calls after each evaluation (`itorl train` draws an episode's
  /// pictures into the event stream there).
  void on_evaluation(EvaluationHook hook);

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace itorl::algos
