#pragma once
// algos::Method: what the `method` config key means. A method names the actor and critic
// architectures it uses by default (`actor.arch`, `critic.arch`), the learning algorithm and
// the settings it implies (a preset: it never overrides what the user set). Paper Sec. 5.2
// (baselines) and 5.4 (ablations).

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace itorl::algos {

struct Method {
  std::string name;
  std::string actor;      ///< default actor architecture (models::Registry name); "" for none
  std::string critic;     ///< default critic architecture; "" when the algorithm has none
  std::string algorithm;  ///< "sac", "bc" or "none" (track: evaluated, never trained)
  /// Config values the method implies, e.g. {"reward": {"itor": false}}: applied over the
  /// suite's preset, under what the user set.
  nlohmann::json preset;
};

/// Every method, in the paper's table order: daac, dcrl, trans_bc, cbmrl, then the ablations
/// daac_transformer, daac_no_itor_reward, daac_no_clip, daac_reference (DAAC with the public
/// reference's training choices), then plain SAC (sac: mlp networks that
/// never read the demo, the env's reward, episodes the env draws; for Gymnasium's own tasks and
/// for training experts), then track (the demo-tracing floor: no networks, nothing learned).
const std::vector<Method>& methods();
/// The method `name`; an Error naming the `method` key and listing the known names otherwise.
const Method& method(const std::string& name);

/// Builds, and drops, the actor and one critic (none for BC) that a resolved run config
/// describes for a task of these dimensions: what only building tells (`heads` not dividing
/// `embed`, a plugin refusing its options) fails in milliseconds with an Error, not when the
/// run starts (a privileged critic: S + F inputs). `itorl suite` checks each method and task this
/// way before its first run. Defined with the trainer (it needs torch; this header does not).
void check_networks(const nlohmann::json& config, int observation_dim, int action_dim,
                    int task_param_dim, int feature_dim);

}  // namespace itorl::algos
