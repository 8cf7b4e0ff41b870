#include "algos/methods.h"

#include "core/error.h"

namespace itorl::algos {

const std::vector<Method>& methods() {
  static const std::vector<Method> list = [] {
    const nlohmann::json ending_reward = {{"reward", {{"itor", false}}}};
    return std::vector<Method>{
        {"daac", "da", "da", "sac", nlohmann::json::object(),
         "DAAC: demo-attention actor and critics, SAC with the imitator reward"},
        {"dcrl", "transformer", "transformer", "sac", ending_reward,
         "DCRL: Transformer demo encoder, SAC with the ending reward only"},
        {"trans_bc", "transformer", "", "bc", nlohmann::json::object(),
         "TRANS-BC: Transformer demo encoder, behaviour cloning on the demos (no interaction)"},
        {"cbmrl", "gru", "gru", "sac", ending_reward,
         "CbMRL: GRU demo context and MLP policy, SAC with the ending reward only"},
        {"daac_transformer", "transformer", "transformer", "sac", nlohmann::json::object(),
         "DAAC using Transformer: a standard Transformer for actor and critics, imitator reward"},
        {"daac_no_itor_reward", "da", "da", "sac", ending_reward,
         "DAAC w/o ItorL reward: DA networks, the ending reward only"},
        {"daac_no_clip",
         "da",
         "da",
         "sac",
         {{"reward", {{"clip", false}}}},
         "DAAC w/o clip: the imitator reward with eta = infinity"},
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
