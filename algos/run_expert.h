#pragma once
// An expert for the control domain from a trained policy: a run of method `sac`
// (mlp networks, the goal revealed), acting deterministically on the env's revealed
// observation. control/pusher records its demos with one (no scripted Pusher expert is known to
// work); envs reach it through envs::set_control_expert_loader, which this installs.

#include <memory>
#include <string>

// Declared only: the framework's headers name no concrete domain's (ARCHITECTURE.md); the
// definitions are envs/control/control_env.h's and control_expert.h's.
namespace itorl::envs {
enum class ControlKind;
class ControlExpert;
}  // namespace itorl::envs

namespace itorl::algos {

/// Loads the expert in `folder` for `kind`: a policy folder (itorl export) or a run folder. An
/// Error naming the file and field if it is not a policy of method sac on that kind's suite
/// with the goal revealed.
std::unique_ptr<envs::ControlExpert> load_run_expert(envs::ControlKind kind,
                                                     const std::string& folder);

/// The expert itorl ships for `kind` (data/experts/control_<kind>, core::data_file); an Error
/// naming control.pusher_expert if it is not found.
std::string shipped_expert(envs::ControlKind kind);

/// Installs load_run_expert as the control domain's expert loader (the command line does);
/// an empty control.pusher_expert loads shipped_expert().
void install_control_expert_loader();

}  // namespace itorl::algos
