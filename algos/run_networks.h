#pragma once
// The networks a run's resolved config describes: the ModelSpec of its demos, the architecture
// each section names, and building them (the trainer, eval and render, the study's up-front
// check of every method and task: algos::check_networks in methods.h).

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "algos/methods.h"
#include "core/demo.h"
#include "envs/env.h"
#include "models/networks.h"

namespace itorl::algos {

/// How the networks' inputs are scaled (config section "normalize"): each observation dimension
/// by its mean and std on the training demos, the std floored so that a dimension nearly constant
/// on the demos (a maze ray that never meets a wall) does not turn small deviations into huge
/// inputs.
struct NormalizeOptions {
  /// The floor: std_floor itself (relative false: in the observation's own units, 0.1 of the
  /// maze's world units), or std_floor times the median of the dimensions' stds (relative true:
  /// follows the domain's scale; the robot domains' presets, whose metres and radians 0.1 would
  /// squash up to 10x).
  double std_floor = 0.1;
  bool relative = false;

  /// The valid interval of each numeric field (core::Config::set_ranges' form: "[lo, hi]",
  /// "(lo, hi]"), beside its default: what the config accepts for this section.
  static nlohmann::json ranges() { return {{"std_floor", "(0, 1e6]"}}; }
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(NormalizeOptions, std_floor, relative)
/// Checks the options; an Error names the key ("normalize.std_floor").
void validate(const NormalizeOptions& options);

/// The ModelSpec of a demo set: dimensions, and observation normalisation measured on its
/// train split once at start-up, the std floored as `normalize` says.
models::ModelSpec model_spec(const core::DemoSet& demos, const NormalizeOptions& normalize);
/// model_spec with the normalize section of a run's resolved config.
models::ModelSpec model_spec(const core::DemoSet& demos, const nlohmann::json& config);
/// The config's normalize section (the defaults if it has none).
NormalizeOptions normalize_options(const nlohmann::json& config);
/// `critic.privileged`: the critics see the env's reward features (maze: true x, y) beside the
/// visited and the demo states, as the public reference's critic sees the agent's position
/// while its actor sees rays only. False when the config has no such key.
bool privileged_critic(const nlohmann::json& config);
/// The critics' ModelSpec: model_spec's, and with `critic.privileged` F more inputs (the
/// features, their mean and std measured on the training demos as the observations' are).
models::ModelSpec critic_spec(const core::DemoSet& demos, const nlohmann::json& config);
/// `actor.action_scale` (1 when the config has none): how much wider than the env's box the
/// policy acts (algos::action_bounds); an Error naming the key unless in [1, 10].
double action_scale(const nlohmann::json& config);
/// The box the run's policy acts in: the env's, widened by action_scale(config).
models::ActionBounds policy_bounds(const envs::EnvSpec& spec, const nlohmann::json& config);
/// The architecture a config section names (`actor.arch`, `critic.arch`; "" if none).
std::string arch(const nlohmann::json& config, const char* section);
/// A section's options for its architecture: without `arch` and the framework's own keys
/// (`actor.action_scale`, `critic.privileged`).
nlohmann::json arch_options(const nlohmann::json& config, const char* section);
/// The critic architecture of a SAC method; an Error naming `critic.arch` if it has none.
std::string sac_critic_arch(const nlohmann::json& config, const Method& m);
/// Builds the actor a run's config describes (for eval and render of a trained run).
std::shared_ptr<models::Actor> make_run_actor(const nlohmann::json& config,
                                              const core::DemoSet& demos);

}  // namespace itorl::algos
