#pragma once
// algos::evaluate: success rates on the seen (train), new_demo and new_map demos, with
// deterministic actions and obstacles drawn per episode from fixed seeds.

#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "core/demo.h"
#include "envs/task_suite.h"
#include "models/networks.h"

namespace itorl::algos {

struct EvalOptions {
  int episodes = 100;     ///< at most this many demos per split (spread evenly over the split)
  uint64_t seed = 12345;  ///< episode i of a split draws its obstacles from seed + i
  int envs = 16;          ///< episodes run side by side
  /// A diagnostic, not a config key (`itorl eval --demo-shift K`): the policy is handed, instead
  /// of the demo of its episode's task, the demo K places further along the same split
  /// (cyclically). A policy that reads its demo fails; one that recognises the task from the
  /// scene alone keeps its success. 0: the episode's own demo.
  int demo_shift = 0;
};
/// JSON with the config's fields (demo_shift is not one); missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(EvalOptions, episodes, seed, envs)

/// Per split name ("seen", "new_demo", "new_map"; absent splits left out): success rate,
/// mean return (env reward), mean length, episodes.
struct SplitResult {
  double success = 0, ret = 0, length = 0;
  int episodes = 0;
  /// The binomial standard error of `success`, √(p (1 - p) / n) (0 without episodes).
  double success_se() const;
};
std::map<std::string, SplitResult> evaluate(models::Actor& actor, const envs::TaskSuite& suite,
                                            const core::DemoSet& demos, const EvalOptions& options,
                                            int threads = 1, const std::string& only_split = "");

/// One of `count` parts of an evaluation: episode j of a split (its demo and its seed fixed by
/// j) belongs to part j mod count, so the parts together are exactly the whole evaluation.
struct EvalShard {
  int index = 0, count = 1;
};
/// The sums of part `shard` of evaluate(): success, ret and length summed over its episodes;
/// every split with demos is present, with episodes 0 if the part has none of it.
std::map<std::string, SplitResult> evaluate_sums(models::Actor& actor, const envs::TaskSuite& suite,
                                                 const core::DemoSet& demos,
                                                 const EvalOptions& options, int threads,
                                                 const std::string& only_split, EvalShard shard);
/// Sums (of all parts) → means.
std::map<std::string, SplitResult> means_of(std::map<std::string, SplitResult> sums);

/// The JSON of eval/<step>.json: per split success, success_se, return, length, episodes.
nlohmann::json to_json(const std::map<std::string, SplitResult>& results, int64_t step);

/// "train" is reported as "seen".
std::string report_name(const std::string& split);

}  // namespace itorl::algos
