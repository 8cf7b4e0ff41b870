#pragma once
// envs::PolicyExpert: a trained policy that a domain records its demos with, where no scripted
// expert works (control/pusher's). A domain says what the policy must be (a PolicyExpertRequest:
// the folder, the suite and method it was trained with, the config values it needs, the env it
// acts in); the learning layer loads it (algos::install_policy_expert_loader, installed by the
// run layer's composition root, experiment::wire_services). A domain-neutral seam: the framework's
// code names no concrete domain, and no torch is needed here (ARCHITECTURE.md).

#include <Eigen/Core>

#include <functional>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "envs/env.h"

namespace itorl::envs {

/// What a domain asks of the policy it records with.
struct PolicyExpertRequest {
  std::string folder;  ///< a policy folder (itorl export) or a run folder
  std::string field;   ///< the config key that named it, for errors ("control.pusher_expert")
  std::string suite;   ///< the suite it must have been trained on ("control/pusher")
  std::string method;  ///< the method it must be of ("sac")
  /// Config values it must have been trained with, as a JSON object of sections
  /// ({"control": {"reveal_goal": true}}), and why (the error's words when one differs).
  nlohmann::json required = nlohmann::json::object();
  std::string why;
  EnvSpec spec;  ///< the env it acts in: its observation size and action bounds
};

/// A trained policy acting deterministically on one observation, its action inside the
/// request's bounds.
class PolicyExpert {
 public:
  virtual ~PolicyExpert() = default;
  /// The observation size it acts on (load_policy_expert checks it against the request's).
  virtual int observation_dim() const = 0;
  virtual Eigen::VectorXf act(const Eigen::VectorXf& observation) = 0;
};

/// Loads the policy a request names; an Error naming the file and field when it is not such a
/// policy.
using PolicyExpertLoader =
    std::function<std::unique_ptr<PolicyExpert>(const PolicyExpertRequest& request)>;

/// Installs the loader (thread-safe; the last one installed is used).
void set_policy_expert_loader(PolicyExpertLoader loader);

/// The installed loader's policy for `request`; an Error naming request.field when no loader is
/// installed (a program without the learning layer), it loaded nothing, or the policy acts on
/// another observation size than request.spec's.
std::unique_ptr<PolicyExpert> load_policy_expert(const PolicyExpertRequest& request);

}  // namespace itorl::envs
