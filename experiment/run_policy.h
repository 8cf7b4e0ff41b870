#pragma once
// A trained run's policy: its config (a run folder's config.json, or an exported policy
// folder's policy.json), its actor (the latest checkpoint, else the kept policy/), its best/,
// and keeping its policy beside a finished run (what a committed run folder carries instead of
// its checkpoints).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace itorl::core {
class Config;
struct DemoSet;
}  // namespace itorl::core
namespace itorl::models {
class Actor;
}  // namespace itorl::models

namespace itorl::experiment {

/// An exported policy folder (itorl export: policy.json, policy.pt) given where a run folder is
/// expected: no config.json of its own.
bool is_policy_only(const std::string& folder);

/// A run folder's config.json, or an exported policy folder's policy.json (which records the
/// run's resolved config beside its "policy" section), with `sets` applied: itorl eval, render
/// and report take either.
core::Config load_run_or_policy_config(const std::string& folder,
                                       const std::vector<std::string>& sets);

/// A trained run's actor: from checkpoints/latest.pt, else from algos::kept_policy_folder(run).
/// `source` says which, for progress output ("checkpoint at N env steps").
struct TrainedActor {
  std::shared_ptr<models::Actor> actor;
  int64_t env_steps = 0;
  std::string source;
};
/// Throws a core::Error naming both places when the run has neither.
TrainedActor load_trained_actor(const std::string& run, const core::Config& config,
                                const core::DemoSet& own);

/// A run's best/ (train.keep_best), or an Error saying why there is none.
std::string best_policy_folder(const std::string& run, const core::Config& config);

/// Exports a finished run's actor (its latest checkpoint) to algos::kept_policy_folder(run) (what
/// `itorl eval`, `render --run` and `report --run` use when the run has no checkpoint), whole or
/// not at all; nothing if it is there already or the run has no checkpoint. Returns the folder
/// and the policy's size, or "" if it did nothing.
std::string keep_run_policy(const std::string& run);

}  // namespace itorl::experiment
