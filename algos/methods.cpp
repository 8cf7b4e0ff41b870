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
