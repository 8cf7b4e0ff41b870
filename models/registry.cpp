#include "models/registry.h"

#include <cmath>

#include "core/config.h"
#include "core/error.h"

namespace itorl::models {
namespace {

template <class Map>
[[noreturn]] void unknown(const char* kind, const std::string& name, const Map& map) {
  std::string known;
  for (const auto& [n, entry] : map) known += (known.empty() ? "" : ", ") + n;
  throw core::Error("", kind, "unknown architecture '" + name + "' (known: " + known + ")");
}

// An architecture's options over its defaults, each number checked against option_ranges().
nlohmann::json merged(const nlohmann::json& defaults, const nlohmann::json& options) {
  if (!defaults.is_object() || !options.is_object() || options.empty()) return defaults;
  core::Config checked(defaults);
  checked.set_ranges(option_ranges(defaults));
  checked.merge(options, "");
  return checked.values();
}

// An architecture's sizes, checked: an object of presets, each a subset of the defaults' keys
// within their intervals.
nlohmann::json checked_sizes(const char* kind, const std::string& name,
                             const nlohmann::json& defaults, nlohmann::json sizes) {
  auto refuse = [&](const std::string& why) {
    throw core::Error("", kind, "architecture '" + name + "': " + why);
  };
  if (sizes.is_null()) return nlohmann::json::object();
  if (!sizes.is_object()) refuse("its sizes must be an object of presets, e.g. {\"tiny\": {...}}");
  for (const auto& [preset, options] : sizes.items()) {
    if (!options.is_object()) refuse("size '" + preset + "' must be an object of options");
    for (const auto& [key, value] : options.items())
      if (!defaults.is_object() || !defaults.contains(key))
        refuse("size '" + preset + "' sets '" + key + "', which is not one of its options");
    try {
      merged(defaults, options);
    } catch (const core::Error& e) {
      refuse("size '" + preset + "': " + e.field() + " " + e.message());
    }
  }
  return sizes;
}

}  // namespace

nlohmann::json option_ranges(const nlohmann::json& defaults) {
  nlohmann::json ranges = nlohmann::json::object();
  if (!defaults.is_object()) return ranges;
  for (auto it = defaults.begin(); it != defaults.end(); ++it) {
    const std::string& key = it.key();
    auto ends_with = [&key](const std::string& tail) {
      return key.size() >= tail.size() &&
             key.compare(key.size() - tail.size(), tail.size(), tail) == 0;
    };
    if (!it->is_number()) continue;
    const double d = it->get<double>();
    // A default outside its convention (a plug-in's own meaning) leaves the option unchecked.
    if (ends_with("dropout")) {
      if (d >= 0 && d < 1) ranges[key] = "[0, 1)";
    } else if (ends_with("layers") && it->is_number_integer()) {
      if (d >= 0 && d <= 1000) ranges[key] = "[0, 1000]";
    } else if (it->is_number_integer()) {
      if (d >= 1 && d <= 1e6) ranges[key] = "[1, 1e6]";  // widths, heads, embeddings
    } else if (std::abs(d) <= 1e6) {
      ranges[key] = "[-1e6, 1e6]";
    }
  }
  return ranges;
}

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

void Registry::add_actor(const std::string& name, ActorFactory factory, nlohmann::json defaults,
                         nlohmann::json sizes) {
  if (name.empty()) throw core::Error("", "actor", "an architecture needs a name");
  if (actors_.count(name))
    throw core::Error("", "actor", "architecture '" + name + "' is registered twice");
  actor_sizes_[name] = checked_sizes("actor", name, defaults, std::move(sizes));
  actors_.emplace(name, std::make_pair(std::move(factory), std::move(defaults)));
}

void Registry::add_critic(const std::string& name, CriticFactory factory, nlohmann::json defaults,
                          nlohmann::json sizes) {
  if (name.empty()) throw core::Error("", "critic", "an architecture needs a name");
  if (critics_.count(name))
    throw core::Error("", "critic", "architecture '" + name + "' is registered twice");
  critic_sizes_[name] = checked_sizes("critic", name, defaults, std::move(sizes));
  critics_.emplace(name, std::make_pair(std::move(factory), std::move(defaults)));
}

void Registry::add_actor(const std::string& name, ActorFactory factory, nlohmann::json defaults) {
  add_actor(name, std::move(factory), std::move(defaults), nlohmann::json::object());
}

void Registry::add_critic(const std::string& name, CriticFactory factory, nlohmann::json defaults) {
  add_critic(name, std::move(factory), std::move(defaults), nlohmann::json::object());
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

nlohmann::json Registry::actor_size(const std::string& name, const std::string& preset) const {
  if (!actors_.count(name)) unknown("actor", name, actors_);
  return actor_sizes_.at(name).value(preset, nlohmann::json::object());
}

nlohmann::json Registry::critic_size(const std::string& name, const std::string& preset) const {
  if (!critics_.count(name)) unknown("critic", name, critics_);
  return critic_sizes_.at(name).value(preset, nlohmann::json::object());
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
