#pragma once
// algos::Collector: the collection half of the paper's Algorithm 2. It owns the envs and the
// episodes in progress: each episode starts on a random state of a random training demo (paper
// App. C.2: the env restores "demo d, step k, noise σ" its own way), acts with the policy under
// that demo (uniformly inside the action bounds during warm-up), and stores every transition
// with R_Itor, computed at collection, in the demo's replay buffer.

#include <torch/torch.h>

#include <memory>
#include <vector>

#include "algos/imitator_reward.h"
#include "algos/policy.h"
#include "algos/replay.h"
#include "core/demo.h"
#include "core/rng.h"
#include "envs/task_suite.h"
#include "envs/vec_env.h"

namespace itorl::algos {

/// Not thread-safe; steps its envs on `threads` threads (envs::VecEnv).
class Collector {
 public:
  /// `train_demos` (indexed as the replay buffer is), `reward`, `replay`, `policy` and `rng`
  /// are not owned and must outlive this. `rng` is the trainer's stream: starts, warm-up
  /// actions and batches draw from it in the order the loop runs. Starts every episode.
  /// `env_starts` (train.starts "env", plain RL): every episode is one the env draws from its
  /// seed (a Task with no start, goal or demo); a random training demo is still named for it, as
  /// the replay buffer files transitions by demo (and R_Itor, if on, reads it).
  Collector(const envs::TaskSuite& suite, std::vector<const core::Demo*> train_demos, int envs,
            int threads, double start_noise, const ImitatorReward& reward, ReplayBuffer& replay,
            DemoPolicy& policy, core::Rng& rng, bool env_starts = false);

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

  /// The episodes in progress (demo, seed, start, actions so far) under episode/<i>/.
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
  double start_noise_;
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
  bool env_starts_ = false;
};

}  // namespace itorl::algos
