#pragma once
// The networks a run's resolved config describes: the ModelSpec of its demos, the architecture
// each section names, and building them (the trainer, eval and render, the study's up-front
// check of every method and task: algos::check_networks in methods.h).

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "algos/methods.h"
#include "core/demo.h"
#include "models/networks.h"

namespace itorl::algos {

/// The ModelSpec of a demo set: dimensions, and observation normalisation measured on its
/// train split once at start-up.
models::ModelSpec model_spec(const core::DemoSet& demos);
/// The architecture a config section names (`actor.arch`, `critic.arch`; "" if none).
std::string arch(const nlohmann::json& config, const char* section);
/// A section's options without `arch`.
nlohmann::json arch_options(const nlohmann::json& config, const char* section);
/// The critic architecture of a SAC method; an Error naming `critic.arch` if it has none.
std::string sac_critic_arch(const nlohmann::json& config, const Method& m);
/// Builds the actor a run's config describes (for eval and render of a trained run).
std::shared_ptr<models::Actor> make_run_actor(const nlohmann::json& config,
                                              const core::DemoSet& demos);

}  // namespace itorl::algos
