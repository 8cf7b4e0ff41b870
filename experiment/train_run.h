#pragma once
// experiment::train_run: the library door of a training run, as Stable-Baselines3's learn().
// It owns the run folder's life: the lock, the demos (generated or the config's file, read
// once), config.json and demos.h5, the rank decision, the trainer with its built-in and the
// caller's hooks, resume, and final.json, the mark of a finished run. `itorl train` is argument
// parsing around it.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "algos/train_hooks.h"

namespace itorl::core {
class Config;
}  // namespace itorl::core

namespace itorl::experiment {

struct TrainRunOptions {
  /// Continue the run in run_dir from its latest checkpoint, on its own demos.h5; `config` is
  /// then the run's own (load_run_config of its config.json). false: a new run, refused if
  /// run_dir has a checkpoint.
  bool resume = false;
  /// Train at most this many more minutes in this sitting (> 0; unset: no limit of its own;
  /// train.max_minutes still bounds the run).
  std::optional<double> sitting_minutes;
  /// Hooks the loop calls after its built-in ones (algos::TrainHook; attach() gives them the
  /// trainer).
  std::vector<std::shared_ptr<algos::TrainHook>> hooks;
  /// Built-in hooks replaced by name (algos::Trainer::builtin_hook_names(): "evaluation",
  /// "checkpoint", "progress"); a null hook drops the built-in one. Without the built-in
  /// evaluation nothing writes eval/, metrics.csv, TensorBoard's scalars and pictures or best/
  /// (so train.keep_best is refused). Hooks need a method that trains (`track` is refused).
  std::map<std::string, std::shared_ptr<algos::TrainHook>> replace;
  /// Starts the ranks when the config's `ranks` is above 1 and this process is not already one
  /// of a group (torchrun's RANK and WORLD_SIZE): `itorl train` runs itself once per rank.
  /// Returns their exit code. Unset: such a config is an Error.
  std::function<int(int ranks)> launch_ranks;
  /// Shown each evaluation (algos::to_json's summary, as eval/<env_steps>.json holds it) right
  /// after it is written; false ends the run there, as reaching its budget does (the final
  /// evaluation if that step was not one, the checkpoint, final.json). A method that trains
  /// nothing (`track`) shows its one evaluation. Needs the built-in evaluation and one process
  /// (ranks 1): else an Error before anything is written. Python's itorl.train calls its
  /// callback here.
  std::function<bool(const nlohmann::json& evaluation)> on_evaluation;
};

/// What a sitting ended with.
struct TrainRunResult {
  int exit_code = 0;          ///< 0, or what launch_ranks returned
  bool finished = false;      ///< the run is over and final.json written (now or before)
  int64_t env_steps = 0;      ///< where the run stands (0 when launch_ranks ran it)
  nlohmann::json evaluation;  ///< the run's last evaluation ({} if none: replaced, or launched)
};

/// The refusals that need only the folder, before a config is loaded: a new run (`resume`
/// false) where a checkpoint is ("add --resume"), a resume with no config.json. train_run
/// makes them too; `itorl train` makes them first, so that they come before the config's own.
void check_run_folder(const std::string& run_dir, bool resume);

/// Trains (or, with options.resume, continues) the run in `run_dir` with the resolved `config`
/// (load_config, check_config). A method that learns nothing (`track`) is evaluated instead. On
/// rank 0 prints progress as `itorl train` does. Errors name the file and key (core::Error);
/// nothing is left half-written. A stop request (algos::stop_requested) ends the sitting with a
/// checkpoint.
TrainRunResult train_run(core::Config config, const std::string& run_dir,
                         const TrainRunOptions& options = {});

/// Prints an evaluation (algos::to_json's) one line per split, as `itorl train` and `itorl
/// eval` show it.
void print_evaluation(const nlohmann::json& eval);

}  // namespace itorl::experiment
