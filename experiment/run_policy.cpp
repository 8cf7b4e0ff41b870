#include "experiment/run_policy.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "algos/checkpoint.h"
#include "algos/methods.h"
#include "algos/policy_file.h"
#include "algos/run_networks.h"
#include "core/atomic_file.h"
#include "core/config.h"
#include "core/demo.h"
#include "core/error.h"
#include "core/json_text.h"
#include "experiment/config_schema.h"

namespace itorl::experiment {
namespace fs = std::filesystem;

namespace {

// The actor of a trained run, from its latest checkpoint; the env steps it was written at.
int64_t load_run_actor(const std::string& run, const core::Config& config, models::Actor& actor) {
  const std::string checkpoint = run + "/checkpoints/latest.pt";
  if (!fs::exists(checkpoint))
    throw core::Error(checkpoint, "",
                      "no checkpoint yet (the run has not reached train.checkpoint_every = " +
                          std::to_string(config.get<int64_t>("train.checkpoint_every")) +
                          " env steps, or was stopped before its first), and no kept policy (" +
                          algos::kept_policy_folder(run) +
                          ": `itorl study` keeps one with the study's keep_policy)");
  return algos::load_actor(checkpoint, actor);
}

}  // namespace

bool is_policy_only(const std::string& folder) {
  return !fs::exists(folder + "/config.json") && algos::is_policy_folder(folder);
}

core::Config load_run_or_policy_config(const std::string& folder,
                                       const std::vector<std::string>& sets) {
  if (!is_policy_only(folder)) return load_run_config(folder + "/config.json", sets);
  const std::string file = folder + "/policy.json";
  nlohmann::json config = core::read_json_file(file);
  if (!config.is_object() || !config.contains("policy"))
    throw core::Error(file, "policy", "missing: not a policy folder written by itorl export");
  config.erase("policy");
  // The config as a file of its own (load_run_config reads files), this process's, removed
  // however the load ends.
  const std::string tmp =
      (fs::temp_directory_path() / ("itorl-policy-config-" + std::to_string(getpid()) + ".json"))
          .string();
  struct Remove {
    const std::string& path;
    ~Remove() {
      std::error_code ignored;
      fs::remove(path, ignored);
    }
  } remove{tmp};
  core::write_file_atomic(tmp, config.dump(2) + "\n");
  try {
    return load_run_config(tmp, sets);
  } catch (const core::Error& e) {
    throw core::Error(e.file().empty() || e.file() == tmp ? file : e.file(), e.field(),
                      e.message());
  }
}

// The actor of a trained run: from its latest checkpoint, else from the policy a suite kept
// (policy/, the study's keep_policy: a committed run has no checkpoints).
TrainedActor load_trained_actor(const std::string& run, const core::Config& config,
                                const core::DemoSet& own) {
  TrainedActor t;
  const std::string kept = is_policy_only(run) ? run : algos::kept_policy_folder(run);
  if (!fs::exists(run + "/checkpoints/latest.pt") && algos::is_policy_folder(kept)) {
    algos::LoadedPolicy policy = algos::load_policy(kept);
    if (policy.observation_dim != own.spec.observation_dim ||
        policy.action_dim != own.spec.action_dim)
      throw core::Error(kept + "/policy.json", "policy",
                        "its dimensions (observations " + std::to_string(policy.observation_dim) +
                            ", actions " + std::to_string(policy.action_dim) +
                            ") are not those of the run's demos (" +
                            std::to_string(own.spec.observation_dim) + ", " +
                            std::to_string(own.spec.action_dim) + ")");
    t.actor = policy.actor;
    t.env_steps = policy.env_steps;
    t.source =
        (kept == run ? std::string("exported policy") : std::string("kept policy (policy/)")) +
        " from " + std::to_string(t.env_steps) + " env steps";
    return t;
  }
  t.actor = algos::make_run_actor(config.values(), own);
  t.env_steps = load_run_actor(run, config, *t.actor);
  t.source = "checkpoint at " + std::to_string(t.env_steps) + " env steps";
  return t;
}

std::string best_policy_folder(const std::string& run, const core::Config& config) {
  const std::string method = config.get<std::string>("method");
  if (algos::method(method).algorithm == "none")
    throw core::Error(run, "--best",
                      "method " + method + " learns nothing: there is no best policy");
  const std::string best = run + "/best";
  if (!algos::is_policy_folder(best))
    throw core::Error(best, "--best",
                      "no best policy: the run keeps one only with train.keep_best set, from "
                      "its first evaluation on");
  return best;
}

std::string keep_run_policy(const std::string& run) {
  const std::string out = algos::kept_policy_folder(run);
  if (algos::is_policy_folder(out) || !fs::exists(run + "/checkpoints/latest.pt")) return "";
  // Exported beside, then renamed: a policy/ folder is whole or absent. The temporary's name
  // is one .gitignore leaves out (*.tmp.*).
  const std::string partial = out + ".tmp.export";
  fs::remove_all(partial);
  algos::export_policy(run, partial);
  fs::remove_all(out);  // a policy/ without policy.json, left by hand
  fs::rename(partial, out);
  const auto bytes = fs::file_size(out + "/policy.pt");
  char text[64];
  std::snprintf(text, sizeof text, " (%.0f kB)", static_cast<double>(bytes) / 1e3);
  return out + text;
}

}  // namespace itorl::experiment
