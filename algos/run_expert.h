#pragma once
// An expert for the control domain from a trained run: the policy of a run of method `sac`
// (mlp networks, the goal revealed), acting deterministically on the env's revealed
// observation. control/pusher records its demos with one (no scripted Pusher expert is known to
// work); envs reach it through envs::set_control_expert_loader, which this installs.

#include <memory>
#include <string>

#include "envs/control/control_suite.h"

namespace itorl::algos {

/// Loads the expert in run folder `run` for `kind`. An Error naming the run's file and field if
/// it is not a finished-enough run of method sac on that kind's suite with the goal revealed.
std::unique_ptr<envs::ControlExpert> load_run_expert(envs::ControlKind kind,
                                                     const std::string& run);

/// Installs load_run_expert as the control domain's expert loader (the command line does).
void install_control_expert_loader();

}  // namespace itorl::algos
