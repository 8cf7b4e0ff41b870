#pragma once
// envs::ControlSuite: control/reacher and control/pusher, one task per demo (a target or goal
// drawn from the suite's seed, Gymnasium's start distribution), recorded by the kind's expert; a
// task the expert fails is redrawn, and the rate it succeeded at is reported (DemoSet::notes).
// The expert of Pusher is a trained policy (a method-sac run with the goal revealed), loaded
// through the domain-neutral seam of envs/policy_expert.h.

#include <memory>
#include <string>

#include "envs/control/control_expert.h"
#include "envs/policy_expert.h"
#include "envs/task_suite.h"

namespace itorl::envs {

/// What control/<kind>'s policy expert must be: a run of method sac on that suite with the goal
/// revealed (control.reveal_goal), acting on the revealed observation; `path` is
/// ControlOptions::pusher_expert, "" for the one itorl ships (data/experts/control_<kind>,
/// looked up here: a missing one is an Error naming control.pusher_expert).
PolicyExpertRequest control_expert_request(ControlKind kind, const std::string& path);

/// A policy expert (from load_policy_expert) acting on a control env's revealed observation.
std::unique_ptr<ControlExpert> control_policy_expert(std::unique_ptr<PolicyExpert> policy);

class ControlSuite : public TaskSuite {
 public:
  ControlSuite(const SuiteOptions& suite, ControlOptions options);

  const std::string& name() const override { return suite_.name; }
  const EnvSpec& spec() const override { return spec_; }
  nlohmann::json env_options() const override { return options_; }
  std::unique_ptr<Env> make_env() const override;
  core::DemoSet generate(uint64_t seed, core::Progress* progress) const override;
  /// A top view (x-y) and a side view (x-z) beside it, a line above for the title.
  core::Box picture_world() const override;
  /// Both views: the arm as it is in `env`, the goal, the demo's tip path (red, lighter later),
  /// the agent's (blue dots, lighter later); Pusher also the object's paths.
  void draw(core::Canvas& canvas, const Env& env, const core::Demo& demo,
            const core::MatrixRF& path, const std::string& title) const override;

  ControlKind kind() const { return kind_; }
  /// The expert of this suite's kind (Pusher's through the installed loader, or random actions
  /// drawn from `seed`).
  std::unique_ptr<ControlExpert> make_expert(uint64_t seed = 0) const;
  /// Records `expert` on `task`; false (and no demo) if the episode did not succeed.
  bool record_expert(ControlEnv& env, ControlExpert& expert, const core::TaskInfo& task,
                     core::Demo* demo) const;

 private:
  SuiteOptions suite_;
  ControlOptions options_;
  ControlKind kind_;
  EnvSpec spec_;
};

}  // namespace itorl::envs
