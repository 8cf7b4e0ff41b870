#pragma once
// The learning layer's side of envs/policy_expert.h: a trained policy (a run folder, or a policy
// folder from `itorl export`) acting deterministically as a domain's expert. What the policy must
// be comes from the domain's request; nothing here names a concrete domain (ARCHITECTURE.md).

#include <memory>

namespace itorl::envs {
struct PolicyExpertRequest;
class PolicyExpert;
}  // namespace itorl::envs

namespace itorl::algos {

/// Loads the policy `request` names (request.folder: a policy folder or a run folder). An Error
/// naming the file and field if it is not of request.method on request.suite, lacks one of
/// request.required's values, or acts on another observation size than request.spec's.
/// (Named apart from envs::load_policy_expert, which calls the installed loader.)
std::unique_ptr<envs::PolicyExpert> load_trained_expert(const envs::PolicyExpertRequest& request);

/// Installs load_trained_expert as the domains' policy-expert loader (the command line does, and
/// the tests that record control/pusher's demos).
void install_policy_expert_loader();

}  // namespace itorl::algos
