#pragma once
// A trained policy on its own: the actor of a run with what building it needs, in a folder of
// two small files that loads without the run's replay, critics, optimisers or demo file.
// `itorl export` writes one; control/pusher's expert ships as one (data/experts/control_pusher).
//
//   policy.json   the run's resolved config, plus a section "policy": observation_dim,
//                 action_dim, task_param_dim (the actor's dimensions), env_steps (of the
//                 checkpoint exported), from (the run folder, absolute) and, from
//                 `itorl export`, demos_digest (core::demo_digest of the run's demos)
//   policy.pt     a torch archive holding "actor": its parameters and buffers (the observation
//                 normaliser included)

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "models/networks.h"

namespace itorl::algos {

/// Writes the actor of run folder `run` (its latest checkpoint) as a policy folder `out`. `out`
/// is created; one that exists and is not empty is refused. policy.pt is written before
/// policy.json, each atomically, so a folder holding policy.json is complete.
void export_policy(const std::string& run, const std::string& out);

/// Writes `actor` as a policy folder `out` (created): policy.pt, then policy.json, each atomically.
/// policy.json is `config` plus the section "policy" (the dimensions of `spec`, `env_steps`,
/// `from`) holding also every key of `extra` (e.g. the evaluation that chose it).
void write_policy(const models::Actor& actor, const nlohmann::json& config,
                  const models::ModelSpec& spec, int64_t env_steps, const std::string& from,
                  const std::string& out, const nlohmann::json& extra = nlohmann::json::object());

/// An actor with the config that describes it.
struct LoadedPolicy {
  nlohmann::json config;    ///< the resolved run config
  std::string config_file;  ///< where `config` was read: <folder>/policy.json or config.json
  std::shared_ptr<models::Actor> actor;
  int64_t observation_dim = 0;
  int64_t action_dim = 0;
  int64_t env_steps = -1;  ///< of the checkpoint the actor comes from; -1 if not recorded
};

/// Loads a policy folder (policy.json and policy.pt) or a run folder (config.json, demos.h5 and
/// checkpoints/latest.pt; a run without a checkpoint, as a study commits it, from its kept
/// policy, kept_policy_folder), after the plug-in libraries its config records (their
/// architectures). An Error names the file and field that is missing or does not fit.
LoadedPolicy load_policy(const std::string& folder);

/// True if `folder` holds a policy.json (an exported policy rather than a run).
bool is_policy_folder(const std::string& folder);

/// Where a study keeps a finished run's policy (`keep_policy`): <run>/policy. What acts for the
/// run once its checkpoints are gone.
std::string kept_policy_folder(const std::string& run);

}  // namespace itorl::algos
