#include "models/registry.h"

#include "core/error.h"

namespace itorl::models {
namespace {

template <class Map>
[[noreturn]] void unknown(const char* kind, const std::string& name, const Map& map) {
  std::string known;
  for (const auto& [n, entry] : map) known += (known.empty() ? "" : ", ") + n;
  throw core::Error("", kind, "unknown architecture '" + name + "' (known: " + known + ")");
}

nlohmann::json merged(const nlohmann::json& defaults, const nlohmann::json& options) {
  nlohmann::json out = defaults;
  if (options.is_object()) out.update(options);
  return out;
}

}  // namespace

Registry& Registry::global() {
  static Registry registry = [] {
    Registry r;
    register_da_networks(r);
    register_baseline_networks(r);
    register_mlp_networks(r);
    return r;
  }();
  return registry;
}

void Registry::add_actor(const std::string& name, ActorFactory factory, nlohmann::json defaults) {
  if (name.empty()) throw core::Error("", "actor", "an architecture needs a name");
  if (!actors_.emplace(name, std::make_pair(std::move(factory), std::move(defaults))).second)
    throw core::Error("", "actor", "architecture '" + name + "' is registered twice");
}

void Registry::add_critic(const std::string& name, CriticFactory factory, nlohmann::json defaults) {
  if (name.empty()) throw core::Error("", "critic", "an architecture needs a name");
  if (!critics_.emplace(name, std::make_pair(std::move(factory), std::move(defaults))).second)
    throw core::Error("", "critic", "architecture '" + name + "' is registered twice");
}

void Registry::add_critic_ensemble(const std::string& name, CriticEnsembleFactory factory) {
  if (name.empty()) throw core::Error("", "critic", "an architecture needs a name");
  if (!ensembles_.emplace(name, std::move(factory)).second)
    throw core::Error("", "critic", "the ensemble of '" + name + "' is registered twice");
}

std::shared_ptr<CriticEnsemble> Registry::make_critics(const std::string& name,
                                                       const ModelSpec& spec,
                                                       const nlohmann::json& options,
                                                       int64_t members) const {
  const auto it = critics_.find(name);
  if (it == critics_.end()) unknown("critic", name, critics_);
  if (members < 1) throw core::Error("", "critic", "an ensemble needs at least one member");
  const nlohmann::json o = merged(it->second.second, options);
  // The singles first, one after another: their draws are the members' initial weights.
  std::vector<std::shared_ptr<Critic>> singles;
  for (int64_t i = 0; i < members; ++i) singles.push_back(it->second.first(spec, o));
  const auto stacked = ensembles_.find(name);
  if (stacked == ensembles_.end())
    return std::make_shared<CriticList>(
        std::move(singles), [make = it->second.first, spec, o] { return make(spec, o); });
  std::shared_ptr<CriticEnsemble> ensemble = stacked->second(spec, o, members);
  if (!ensemble || ensemble->size() != members)
    throw core::Error(
        "", "critic",
        "the ensemble of '" + name + "' did not build " + std::to_string(members) + " members");
  for (int64_t i = 0; i < members; ++i) ensemble->load_member(i, *singles[static_cast<size_t>(i)]);
  return ensemble;
}

std::shared_ptr<Actor> Registry::make_actor(const std::string& name, const ModelSpec& spec,
                                            const nlohmann::json& options) const {
  const auto it = actors_.find(name);
  if (it == actors_.end()) unknown("actor", name, actors_);
  return it->second.first(spec, merged(it->second.second, options));
}

std::shared_ptr<Critic> Registry::make_critic(const std::string& name, const ModelSpec& spec,
                                              const nlohmann::json& options) const {
  const auto it = critics_.find(name);
  if (it == critics_.end()) unknown("critic", name, critics_);
  return it->second.first(spec, merged(it->second.second, options));
}

const nlohmann::json& Registry::actor_defaults(const std::string& name) const {
  const auto it = actors_.find(name);
  if (it == actors_.end()) unknown("actor", name, actors_);
  return it->second.second;
}

const nlohmann::json& Registry::critic_defaults(const std::string& name) const {
  const auto it = critics_.find(name);
  if (it == critics_.end()) unknown("critic", name, critics_);
  return it->second.second;
}

std::vector<std::string> Registry::actor_names() const {
  std::vector<std::string> out;
  for (const auto& [n, e] : actors_) out.push_back(n);
  return out;
}

std::vector<std::string> Registry::critic_names() const {
  std::vector<std::string> out;
  for (const auto& [n, e] : critics_) out.push_back(n);
  return out;
}

}  // namespace itorl::models
