#include "algos/methods.h"

#include "core/error.h"

namespace itorl::algos {

const std::vector<Method>& methods() {
  static const std::vector<Method> list = [] {
    const nlohmann::json ending_reward = {{"reward", {{"itor", false}}}};
    return std::vector<Method>{
        {"daac", "da", "da", "sac", nlohmann::json::object()},
        {"dcrl", "transformer", "transformer", "sac", ending_reward},
        {"trans_bc", "transformer", "", "bc", nlohmann::json::object()},
        {"cbmrl", "gru", "gru", "sac", ending_reward},
        {"daac_transformer", "transformer", "transformer", "sac", nlohmann::json::object()},
        {"daac_no_itor_reward", "da", "da", "sac", ending_reward},
        {"daac_no_clip", "da", "da", "sac", {{"reward", {{"clip", false}}}}},
        // DAAC trained as the public reference trains it, at this config's network sizes
        // (../shared/FACTS.md; issue 46): a critic that sees the features (maze: x, y) the
        // actor may not, in the reference's layout (a shared state encoder, self-attention over
        // the values, the action after the attention), (demo state, demo action) as the actor's
        // values, actions to 1.2 times
        // the env's box, each demo's own 1e5 replay, 90 % of episodes on the demos failed most
        // over their last 100, time-outs terminal. Not in it: the maze's fixed 100-step limit
        // (maze.time_limit_factor 0, maze.time_limit_margin 100), its reward
        // (reward.variant reference), its 1788-row batches. The `da` networks only (the keys
        // are theirs).
        {"daac_reference",
         "da",
         "da",
         "sac",
         {{"actor", {{"values", "state_action"}, {"action_scale", 1.2}}},
          {"critic", {{"privileged", true}, {"layout", "reference"}}},
          {"replay", {{"per_demo", 100000}}},
          {"train",
           {{"failure_weighted", 0.9}, {"failure_window", 100}, {"timeout_terminal", true}}}}},
        // Plain SAC (no demo read): the env's own reward, unscaled; Gymnasium's episodes.
        {"sac",
         "mlp",
         "mlp",
         "sac",
         {{"reward", {{"itor", false}, {"alpha", 1.0}}},
          {"replay", {{"demo_fraction", 0.0}}},
          {"train", {{"starts", "env"}}}}},
        // The demo-tracing floor: no networks, no training (algorithm "none"); `itorl train`
        // only evaluates it (algos::TrackPolicy).
        {"track", "", "", "none", nlohmann::json::object()},
    };
  }();
  return list;
}

const Method& method(const std::string& name) {
  std::string known;
  for (const auto& m : methods()) {
    if (m.name == name) return m;
    known += (known.empty() ? "" : ", ") + m.name;
  }
  throw core::Error("", "method", "unknown method '" + name + "' (known: " + known + ")");
}

}  // namespace itorl::algos
