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

// Registers `name` in `map` (an architecture of `kind`), its sizes checked first: a refused
// architecture is not registered.
template <class Map, class Factory>
void add_entry(const char* kind, Map& map, const std::string& name, Factory factory,
               nlohmann::json defaults, nlohmann::json sizes) {
  if (name.empty()) throw core::Error("", kind, "an architecture needs a name");
  if (map.count(name))
    throw core::Error("", kind, "architecture '" + name + "' is registered twice");
  sizes = checked_sizes(kind, name, defaults, std::move(sizes));
  map.emplace(name,
              typename Map::mapped_type{std::move(factory), std::move(defaults), std::move(sizes)});
}

// The entry of architecture `name`, or an Error listing the known ones.
template <class Map>
const typename Map::mapped_type& entry(const char* kind, const Map& map, const std::string& name) {
  const auto it = map.find(name);
  if (it == map.end()) unknown(kind, name, map);
  return it->second;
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
  add_entry("actor", actors_, name, std::move(factory), std::move(defaults), std::move(sizes));
}

void Registry::add_critic(const std::string& name, CriticFactory factory, nlohmann::json defaults,
                          nlohmann::json sizes) {
  add_entry("critic", critics_, name, std::move(factory), std::move(defaults), std::move(sizes));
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
  const auto& e = entry("critic", critics_, name);
  if (members < 1) throw core::Error("", "critic", "an ensemble needs at least one member");
  const nlohmann::json o = merged(e.defaults, options);
  // The singles first, one after another: their draws are the members' initial weights.
  std::vector<std::shared_ptr<Critic>> singles;
  for (int64_t i = 0; i < members; ++i) singles.push_back(e.make(spec, o));
  const auto stacked = ensembles_.find(name);
  if (stacked == ensembles_.end())
    return std::make_shared<CriticList>(std::move(singles),
                                        [make = e.make, spec, o] { return make(spec, o); });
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
  const auto& e = entry("actor", actors_, name);
  return e.make(spec, merged(e.defaults, options));
}

std::shared_ptr<Critic> Registry::make_critic(const std::string& name, const ModelSpec& spec,
                                              const nlohmann::json& options) const {
  const auto& e = entry("critic", critics_, name);
  return e.make(spec, merged(e.defaults, options));
}

const nlohmann::json& Registry::actor_defaults(const std::string& name) const {
  return entry("actor", actors_, name).defaults;
}

const nlohmann::json& Registry::critic_defaults(const std::string& name) const {
  return entry("critic", critics_, name).defaults;
}

nlohmann::json Registry::actor_size(const std::string& name, const std::string& preset) const {
  return entry("actor", actors_, name).sizes.value(preset, nlohmann::json::object());
}

nlohmann::json Registry::critic_size(const std::string& name, const std::string& preset) const {
  return entry("critic", critics_, name).sizes.value(preset, nlohmann::json::object());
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
