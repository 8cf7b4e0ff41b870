#pragma once
// algos::Collector: the collection half of the paper's Algorithm 2. It owns the envs and the
// episodes in progress: each episode starts on a random state of a random training demo (paper
// App. C.2: the env restores "demo d, step k, noise σ" its own way), acts with the policy under
// that demo (uniformly inside the action bounds during warm-up), and stores every transition
// with R_Itor, computed at collection, in the demo's replay buffer.

#include <torch/torch.h>

#include <memory>
#include <vector>

#include "algos/demo_sampler.h"
#include "algos/imitator_reward.h"
#include "algos/policy.h"
#include "algos/replay.h"
#include "core/demo.h"
#include "core/rng.h"
#include "envs/task_suite.h"
#include "envs/vec_env.h"

namespace itorl::algos {

/// How a Collector draws and stores its episodes (the train.* keys of the same names).
struct CollectorOptions {
  int envs = 8;              ///< envs collecting side by side
  int threads = 1;           ///< threads stepping them (envs::VecEnv)
  double start_noise = 0.1;  ///< σ of a start's perturbation, as the env applies it
  /// train.starts "env" (plain RL): every episode is one the env draws from its seed (a Task
  /// with no start, goal or demo); a random training demo is still named for it, as the replay
  /// buffer files transitions by demo (and R_Itor, if on, reads it).
  bool env_starts = false;
  /// A step that runs out of time is stored as terminal; otherwise only the env's own endings
  /// are, and the critic bootstraps past a time-out.
  bool timeout_terminal = false;
  /// The share of episodes whose demo is drawn in proportion to its failure rate over its last
  /// `failure_window` episodes (a demo not yet tried counts as failing; all succeeding: uniform);
  /// the rest uniformly. 0: every draw uniform (the paper); the public reference's 0.9.
  double failure_weighted = 0;
  int failure_window = 100;
};

/// Not thread-safe; steps its envs on `options.threads` threads (envs::VecEnv).
class Collector {
 public:
  /// `train_demos` (indexed as the replay buffer is), `reward`, `replay`, `policy` and `rng`
  /// are not owned and must outlive this. `rng` is the trainer's stream: starts, warm-up
  /// actions and batches draw from it in the order the loop runs. Starts every episode.
  Collector(const envs::TaskSuite& suite, std::vector<const core::Demo*> train_demos,
            const CollectorOptions& options, const ImitatorReward& reward, ReplayBuffer& replay,
            DemoPolicy& policy, core::Rng& rng);

  /// One step of every env: the policy's actions (stochastic), or uniform ones inside the
  /// bounds when `warmup`; stores the transitions and starts new episodes where they ended.
  /// Returns the env steps taken (the number of envs).
  int collect(bool warmup);

  /// R_Itor's terms summed over the steps collected since the last take_reward_tally() (the
  /// trainer's metrics row): their means say which term the dense reward is made of.
  struct RewardTally {
    double state = 0, action = 0;  ///< sums of RewardTerms::state, ::action
    int64_t clipped = 0, steps = 0;
  };
  /// The tally since the last call, and a new one begun.
  RewardTally take_reward_tally();
  const RewardTally& reward_tally() const { return tally_; }
  void set_reward_tally(const RewardTally& tally) { tally_ = tally; }

  /// Episodes finished and those that reached the goal, since the run began.
  int64_t finished() const { return finished_; }
  int64_t successes() const { return successes_; }
  void set_counts(int64_t finished, int64_t successes);
  /// False when the env cannot restore demo states (every episode starts at its demo's first
  /// state): its start_state() returned nothing for the first episode.
  bool starts_on_demo_states() const { return restores_; }

  /// Which demo each new episode follows, and (with failure-weighted draws) the outcomes so far.
  const DemoSampler& sampler() const { return sampler_; }

  /// The episodes in progress (demo, seed, start, actions so far) under episode/<i>/, and with
  /// failure-weighted draws each demo's recent outcomes under collector/outcomes.
  void save(torch::serialize::OutputArchive& archive) const;
  /// Reads them and rebuilds each exactly: reset with its seed and start, replay its actions
  /// (the env contract of envs/env.h). An Error names the field that does not fit.
  void load(torch::serialize::InputArchive& archive);

 private:
  // An episode in progress: enough to rebuild it exactly (reset, then replay its actions).
  struct Episode {
    int demo = 0;
    uint64_t seed = 0;
    std::vector<double> start;
    std::vector<float> actions;  // (steps × A) so far
  };
  void start_episode(int i);  // draws a new episode for env i and resets it
  void reset_env(int i);      // resets env i to episodes_[i] (its demo, start and seed)

  const envs::EnvSpec spec_;
  std::vector<const core::Demo*> train_demos_;
  const CollectorOptions options_;
  const ImitatorReward& reward_;
  ReplayBuffer& replay_;
  DemoPolicy& policy_;
  core::Rng& rng_;
  std::unique_ptr<envs::VecEnv> vec_;
  std::vector<Episode> episodes_;
  core::MatrixRF observations_;  // (N, S) the current observation of each env
  int64_t finished_ = 0, successes_ = 0;
  RewardTally tally_;
  bool restores_ = true;
  DemoSampler sampler_;
};

}  // namespace itorl::algos
