#pragma once
// algos::evaluate: success rates on the seen (train), new_demo and new_map demos, with
// deterministic actions and obstacles drawn per episode from fixed seeds.

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/demo.h"
#include "envs/task_suite.h"
#include "models/networks.h"

namespace itorl::algos {

struct EpisodeRecord;

struct EvalOptions {
  int episodes = 100;     ///< at most this many demos per split (spread evenly over the split)
  uint64_t seed = 12345;  ///< episode i of a split draws its obstacles from seed + i
  int envs = 16;          ///< episodes run side by side
  /// A diagnostic, not a config key (`itorl eval --demo-shift K`): the policy is handed, instead
  /// of the demo of its episode's task, the demo K places further along the same split
  /// (cyclically). A policy that reads its demo fails; one that recognises the task from the
  /// scene alone keeps its success. 0: the episode's own demo.
  int demo_shift = 0;
  /// Episodes start away from their demo's start (paper App. "The Robustness on the Faraway
  /// States"; `itorl eval --start-offset R`): by an offset drawn uniformly from [-R, R] on each
  /// coordinate of the agent's position (Env::offset_start), drawn again while it lands on a
  /// wall. 0: at the demo's start. The reference evaluates with 0.1.
  double start_offset = 0;
  /// Not a config key (`itorl eval --episodes-out`): when set, every episode's EpisodeRecord is
  /// appended to it, each split's in episode order.
  std::vector<EpisodeRecord>* records = nullptr;

  /// The valid interval of each numeric field (core::Config::set_ranges' form: "[lo, hi]",
  /// "(lo, hi]"), beside its default: what the config accepts for this section.
  static nlohmann::json ranges() {
    return {{"episodes", "[1, 1e8]"},
            {"seed", "[0, 1.8446744073709552e19]"},
            {"envs", "[1, 4096]"},
            {"start_offset", "[0, 1000]"}};
  }
};
/// JSON with the config's fields (demo_shift is not one); missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(EvalOptions, episodes, seed, envs, start_offset)

/// One evaluation episode: the task it was to carry out and how it ended.
struct EpisodeRecord {
  std::string split;    ///< the report name: seen, new_demo or new_map
  int episode = 0;      ///< j, its place in the split's evaluation (obstacles from seed + j)
  int demo = 0;         ///< the index in the demo set of its task's demo
  int map_id = 0;       ///< the map of that task
  int demo_steps = 0;   ///< T, that demo's length
  std::string outcome;  ///< "success", the env's failure word (EnvSpec::failure: the maze's
                        ///< "dead", a crash into a wall or an obstacle), "time_limit", or
                        ///< "ended" (ended inside the MDP otherwise)
  int steps = 0;
  double ret = 0;
  /// How far along its task's demo it got: over the episode, the furthest demo step nearest to
  /// the agent in feature space (core::nearest_step), plus one, over T (1: the last step).
  double reached = 0;
  /// The feature-space distance from its last state to the demo's last (the maze: a point
  /// within the goal radius, where the expert stopped).
  double final_distance = 0;
  /// The same to the nearest last state of another training demo of the same map (the maze: a
  /// goal the policy was trained to reach there); NaN where there is none (new maps).
  double other_end_distance = 0;
};

/// Per split name ("seen", "new_demo", "new_map"; absent splits left out): success rate,
/// mean return (env reward), mean length, episodes; and how many episodes crashed or ran out
/// of time (counts, not rates).
struct SplitResult {
  double success = 0, ret = 0, length = 0;
  int episodes = 0;
  int failed = 0, time_limit = 0;
  std::string failure = "failed";  ///< what `failed` counts, in the env's words (EnvSpec::failure)
  /// With a start offset: its range, and the draws skipped because they landed on a wall.
  double start_offset = 0;
  int skipped_starts = 0;
  /// "Does it read the demo" (attention architectures): over the steps acted, how often the
  /// last layer's attention (mean over heads) peaks at the demo step the observation floor
  /// would pick (core::nearest_observation: `track.match=observation`), and at the step nearest
  /// in the env's feature space (core::nearest_step: `track`). Counts; attention_steps 0 when
  /// the policy shows no attention.
  int64_t attention_steps = 0, attention_at_observation = 0, attention_at_features = 0;
  /// The binomial standard error of `success`, √(p (1 - p) / n) (0 without episodes).
  double success_se() const;
};
/// What acts in an evaluation: handed the demos of a batch of episodes (one per env), then asked
/// for deterministic actions (N, A) for the envs' observations (N, S). `envs` are those
/// episodes' envs, for a policy that reads more than the observation (TrackPolicy reads
/// features()); a learned policy reads only `observations`.
class EvalPolicy {
 public:
  virtual ~EvalPolicy() = default;
  virtual void set_demos(const std::vector<const core::Demo*>& demos) = 0;
  virtual core::MatrixRF act(const core::MatrixRF& observations,
                             const std::vector<const envs::Env*>& envs) = 0;
  /// The attention of the last act() over its demos' steps, (N, T) with T the longest demo's,
  /// into `weights`; false (the default) for a policy without attention.
  virtual bool last_attention(core::MatrixRF& weights) const {
    (void)weights;
    return false;
  }
};

/// Method `track`'s options (config section `track`).
struct TrackOptions {
  /// What "the nearest demo step" is measured in. "features": the env's feature space, R_Itor's
  /// (the maze: the true x, y; on the nocoord mazes a privileged reference, not a floor, since
  /// the policies do not observe it). "observation": the observation the learned policies see,
  /// against the demo's s_t, a floor on every task.
  std::string match = "features";
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(TrackOptions, match)
/// Throws core::Error naming `track.match` for a value other than the two above.
void validate(const TrackOptions& options);

/// The demo-tracing floor (method `track`, no learning; paper Prop. 1): in each state it plays
/// the action of its demo's step nearest in the env's feature space (R_Itor's nearest
/// neighbour, core::nearest_step) or in observation space (core::nearest_observation), closed
/// loop, blind to ω. Started on its demo in an unchanged deterministic world it replays the
/// demo exactly; off the demo it plays the action of the nearest demo state rather than
/// steering back to it (it shows what following the demo blindly gives, nothing cleverer).
class TrackPolicy : public EvalPolicy {
 public:
  explicit TrackPolicy(TrackOptions options = {});
  void set_demos(const std::vector<const core::Demo*>& demos) override { demos_ = demos; }
  core::MatrixRF act(const core::MatrixRF& observations,
                     const std::vector<const envs::Env*>& envs) override;

 private:
  bool match_observation_ = false;
  std::vector<const core::Demo*> demos_;
};

/// `actor` acting deterministically in `bounds` (a run's algos::policy_bounds: what it was
/// trained in), or, without them, in the env's own action box (an actor trained with
/// actor.action_scale 1).
std::map<std::string, SplitResult> evaluate(models::Actor& actor, const envs::TaskSuite& suite,
                                            const core::DemoSet& demos, const EvalOptions& options,
                                            int threads = 1, const std::string& only_split = "");
std::map<std::string, SplitResult> evaluate(models::Actor& actor,
                                            const models::ActionBounds& bounds,
                                            const envs::TaskSuite& suite,
                                            const core::DemoSet& demos, const EvalOptions& options,
                                            int threads = 1, const std::string& only_split = "");
/// The same with any policy (`track`'s).
std::map<std::string, SplitResult> evaluate(EvalPolicy& policy, const envs::TaskSuite& suite,
                                            const core::DemoSet& demos, const EvalOptions& options,
                                            int threads = 1, const std::string& only_split = "");

/// One of `count` parts of an evaluation: episode j of a split (its demo and its seed fixed by
/// j) belongs to part j mod count, so the parts together are exactly the whole evaluation.
struct EvalShard {
  int index = 0, count = 1;
};
/// The sums of part `shard` of evaluate(): success, ret and length summed over its episodes;
/// every split with demos is present, with episodes 0 if the part has none of it.
std::map<std::string, SplitResult> evaluate_sums(models::Actor& actor,
                                                 const models::ActionBounds& bounds,
                                                 const envs::TaskSuite& suite,
                                                 const core::DemoSet& demos,
                                                 const EvalOptions& options, int threads,
                                                 const std::string& only_split, EvalShard shard);
std::map<std::string, SplitResult> evaluate_sums(EvalPolicy& policy, const envs::TaskSuite& suite,
                                                 const core::DemoSet& demos,
                                                 const EvalOptions& options, int threads,
                                                 const std::string& only_split, EvalShard shard);
/// Sums (of all parts) → means.
std::map<std::string, SplitResult> means_of(std::map<std::string, SplitResult> sums);

/// The JSON of eval/<step>.json: "failure", the env's word for a failed episode (the maze's
/// "dead"; eval files from before it was written counted under "dead"), then per split success,
/// success_se, return, length, episodes, <failure> and time_limit (how many failed, ran out of
/// time), with a start offset also start_offset and skipped_starts, with attention
/// attention_at_observation and attention_at_features, shares of attention_steps.
nlohmann::json to_json(const std::map<std::string, SplitResult>& results, int64_t step);

/// "train" is reported as "seen".
std::string report_name(const std::string& split);

/// Where episode `episode` of a split starts in evaluate(): `options.start_offset` away from
/// `demo`'s start (from a stream of the episode's own), or {} (the demo's start) at offset 0.
/// Its world is drawn from options.seed + episode. For pictures of exactly the episodes
/// evaluate() ran.
std::vector<double> episode_start(const envs::Env& env, const core::Demo& demo,
                                  const EvalOptions& options, uint64_t episode);

/// min(k, n) of the indices 0..n-1 spread evenly, entry j = ⌊j·n/m⌋: the demos evaluate() runs on
/// a split of n with eval.episodes k (entry j: episode j's demo's place in the split), and the
/// episodes a picture grid shows of those.
std::vector<int> spread_evenly(int n, int k);

}  // namespace itorl::algos
