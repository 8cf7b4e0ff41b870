#pragma once
// algos::Trainer's state, shared by the files the trainer is written in (private to algos/, not
// an interface): trainer.cpp (Algorithm 2's loop, the hooks), trainer_record.cpp (evaluation,
// metrics, TensorBoard, best/, the finite checks) and trainer_checkpoint.cpp (checkpoint sets,
// resume).

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "algos/collector.h"
#include "algos/policy.h"
#include "algos/trainer.h"
#include "core/rng.h"
#include "core/tfevents.h"
#include "envs/registry.h"
#include "models/flop_counter.h"

namespace itorl::algos {

/// The evaluation a run records at `env_steps`: <run_dir>/eval/<env_steps>.json.
inline std::string eval_file(const std::string& run_dir, int64_t env_steps) {
  return run_dir + "/eval/" + std::to_string(env_steps) + ".json";
}

struct Trainer::State {
  std::shared_ptr<const core::DemoSet> demos;
  std::string run_dir;
  TrainOptions train;
  EvalOptions eval;
  SacOptions sac_options;
  int threads = 1;
  std::unique_ptr<envs::TaskSuite> suite;
  std::vector<const core::Demo*> train_demos;
  ImitatorReward reward{RewardOptions{}};
  std::unique_ptr<ReplayBuffer> replay;
  std::shared_ptr<models::Actor> actor;
  std::shared_ptr<models::CriticEnsemble> critics;  // null without a critic (BC)
  std::unique_ptr<Algorithm> algo;                  // SAC or BC
  std::unique_ptr<DemoPolicy> policy;
  core::Rng rng;  // starts, warm-up actions and batches, in the order the loop draws them
  std::unique_ptr<Collector> collector;
  std::vector<std::shared_ptr<TrainHook>> user_hooks;
  // replace_hook(): built-in hooks by name, replaced by these (null: dropped).
  std::map<std::string, std::shared_ptr<TrainHook>> replaced;
  GradientHook gradient_hook;
  std::shared_ptr<ProcessGroup> group;  // null: one process
  int rank = 0, ranks = 1;
  int local_envs = 0, local_batch = 0;  // this rank's shares of train.envs and sac.batch_size
  int local_demos = 0;        // ranks: this rank's share of the batch's demos (0: the replay's own)
  int global_batch = 0;       // the batch all ranks sample together
  int64_t generation = 0;     // checkpoint sets written by ranks (ranks > 1)
  double reduce_seconds = 0;  // this sitting's time in the gradients' all-reduce
  int64_t reduces = 0;
  double update_seconds = 0;  // this sitting's time in updates (gradients, all-reduce, steps)
  int64_t sitting_updates = 0;
  std::optional<models::FlopCount> update_work;  // one update of this sitting, counted
  int64_t env_steps = 0;
  int64_t last_checkpoint = -1;  // env steps of the newest checkpoint on disk (-1: none)
  bool checkpoint_current = false;  // the state is the newest checkpoint's (written or resumed)
  std::map<std::string, double> stat_sum;
  int64_t stat_count = 0;
  nlohmann::json last_eval;    // the latest evaluation of this sitting
  // The env steps of the newest evaluation (-1: none; -2: resumed from a checkpoint written
  // before it was kept): set by each evaluation, kept in each checkpoint, so that a run killed
  // between its final checkpoint and final.json does not evaluate and log its last step twice.
  int64_t evaluated_at = -1;
  double elapsed_before = 0;   // seconds of earlier sittings (resume) and finished run() calls
  double sitting_minutes = 0;  // limit_sitting(); 0: none
  bool run_over = false;       // the last run() ended the run (Trainer::finished)
  std::optional<std::chrono::steady_clock::time_point> sitting;  // set while run() is running
  std::string algorithm;      // "sac" or "bc": the prefix of its statistics' TensorBoard tags
  std::string config_text;    // the resolved config, the event stream's first text
  bool resumed = false;       // resume() ran: the streams continue rather than start over
  bool streams_open = false;  // metrics.csv and the event stream are set up (the first run())
  std::unique_ptr<core::EventWriter> events;  // rank 0 with train.tensorboard; else null
  EvaluationHook evaluation_hook;
  nlohmann::json config;  // the resolved config (written into best/policy.json)
  models::ModelSpec spec;
  // train.keep_best: the evaluation best/ holds (success -1: none yet).
  double best_success = -1, best_return = 0;

  /// Training seconds over all sittings, up to now.
  double elapsed() const {
    return elapsed_before +
           (sitting
                ? std::chrono::duration<double>(std::chrono::steady_clock::now() - *sitting).count()
                : 0.0);
  }
  double train_success() const {
    return collector->finished()
               ? static_cast<double>(collector->successes()) / collector->finished()
               : 0.0;
  }

  bool lead() const { return rank == 0; }
  void iterate();  // one iteration of Algorithm 2: collect (unless BC), update
  void update();
  /// Stops training with an Error (and nonfinite.json, rank 0) if a statistic or a gradient
  /// (before the step) or a parameter (`after_step`) is not finite.
  void check_finite(const std::map<std::string, double>& stats, const Batch& batch,
                    bool after_step);
  void reduce_gradients();  // ranks: the global batch's mean gradient on every rank
  /// Ranks: one decision for all from each rank's `local` one (the run() loop's codes): any
  /// rank's stop request stops every rank; rank 0's clock decides the time limits.
  int agree(int local) {
    const torch::Tensor t = torch::zeros({2}, torch::kFloat64);
    auto a = t.accessor<double, 1>();
    a[0] = local == 1 ? 1 : 0;
    a[1] = lead() && local > 1 ? local : 0;
    group->all_reduce_sum(t);
    return a[0] > 0 ? 1 : static_cast<int>(a[1]);
  }
  /// The evaluation of the actor as it is now (every rank's episodes gathered with ranks).
  nlohmann::json evaluate_now();
  /// evaluate_now(), written to eval/<env_steps>.json by rank 0.
  nlohmann::json evaluate_and_record();
  void log_row(const nlohmann::json& eval, const TrainStatus& status);
  /// Rank 0, once: a new run starts metrics.csv, the event stream and best/ afresh (what a run
  /// that stopped before its first checkpoint left is of no use); a resumed one continues them.
  void open_streams();
  /// Rank 0, train.keep_best: best/ becomes the actor if `evaluation` beats the best so far. The
  /// new folder is written whole beside it (best.new), then renamed in: a crash leaves one whole
  /// folder (best, or best.old, restored by open_streams).
  void keep_best(const nlohmann::json& evaluation);
};

}  // namespace itorl::algos
