#pragma once
// models::Registry: architectures by name, so a config picks them and new ones plug in without
// touching the framework.

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "models/networks.h"

namespace itorl::models {

using ActorFactory =
    std::function<std::shared_ptr<Actor>(const ModelSpec&, const nlohmann::json& options)>;
using CriticFactory =
    std::function<std::shared_ptr<Critic>(const ModelSpec&, const nlohmann::json& options)>;
/// A stacked ensemble of `members` critics of one architecture (options merged as for the single).
using CriticEnsembleFactory = std::function<std::shared_ptr<CriticEnsemble>(
    const ModelSpec&, const nlohmann::json& options, int64_t members)>;

/// Name → factory, with each architecture's default options (its config schema) and its sizes.
/// The global registry holds the built-in architectures; not thread-safe while being modified.
class Registry {
 public:
  /// The process-wide registry, with the built-in architectures ("da") registered.
  static Registry& global();

  /// `sizes`: the options of the architecture at the run sizes it knows, by suite preset name
  /// ({"small": {...}, "tiny": {...}}; each a subset of `defaults`' keys, checked against their
  /// intervals). A run at preset P builds the networks at sizes[P] under the keys its config
  /// sets; a preset the architecture has no size for keeps its defaults (the paper's size).
  void add_actor(const std::string& name, ActorFactory factory, nlohmann::json defaults,
                 nlohmann::json sizes = nlohmann::json::object());
  void add_critic(const std::string& name, CriticFactory factory, nlohmann::json defaults,
                  nlohmann::json sizes = nlohmann::json::object());
  /// A stacked implementation of critic `name`'s ensembles (optional: without one, ensembles of
  /// `name` are CriticLists). It must compute what `members` single critics compute.
  void add_critic_ensemble(const std::string& name, CriticEnsembleFactory factory);
  /// Builds actor `name`; options are merged over its defaults. An Error lists the known names.
  std::shared_ptr<Actor> make_actor(const std::string& name, const ModelSpec& spec,
                                    const nlohmann::json& options) const;
  std::shared_ptr<Critic> make_critic(const std::string& name, const ModelSpec& spec,
                                      const nlohmann::json& options) const;
  /// `members` critics of architecture `name` as one ensemble: the stacked implementation if
  /// one is registered, else a CriticList. Either way member i starts with the weights the i-th
  /// of `members` single critics built one after another would draw.
  std::shared_ptr<CriticEnsemble> make_critics(const std::string& name, const ModelSpec& spec,
                                               const nlohmann::json& options,
                                               int64_t members) const;
  /// True if critic `name` has a stacked ensemble.
  bool has_stacked_ensemble(const std::string& name) const { return ensembles_.count(name) > 0; }
  const nlohmann::json& actor_defaults(const std::string& name) const;
  const nlohmann::json& critic_defaults(const std::string& name) const;
  /// The options of actor (critic) `name` at run size `preset`; {} if it has none.
  nlohmann::json actor_size(const std::string& name, const std::string& preset) const;
  nlohmann::json critic_size(const std::string& name, const std::string& preset) const;
  std::vector<std::string> actor_names() const;
  std::vector<std::string> critic_names() const;
  /// Registration errors of static initialisers (exceptions must not escape them); load_plugin
  /// reports them.
  void report_error(const std::string& message) { errors_.push_back(message); }
  std::vector<std::string> take_errors() { return std::exchange(errors_, {}); }

 private:
  /// An architecture: its factory, its default options and its sizes by preset.
  template <class Factory>
  struct Entry {
    Factory make;
    nlohmann::json defaults, sizes;
  };
  std::map<std::string, Entry<ActorFactory>> actors_;
  std::map<std::string, Entry<CriticFactory>> critics_;
  std::map<std::string, CriticEnsembleFactory> ensembles_;
  std::vector<std::string> errors_;
};

/// The intervals an architecture's numeric options must lie in, by their names: "...dropout"
/// [0, 1), "...layers" [0, 1000], any other integer [1, 1e6] (widths, heads, embeddings), any
/// other number [-1e6, 1e6]. make_actor and make_critic(s) refuse an option outside its
/// interval with an Error naming it (core::Config::set_ranges' message), plug-ins' included;
/// an option whose default lies outside its convention is left unchecked.
nlohmann::json option_ranges(const nlohmann::json& defaults);

/// Registers the DA actor and critic under "da" (called by Registry::global()).
void register_da_networks(Registry& registry);
/// Registers the baselines' "transformer" and "gru" networks (called by Registry::global()).
void register_baseline_networks(Registry& registry);
/// Registers plain SAC's "mlp" networks, which ignore the demo (called by Registry::global()).
void register_mlp_networks(Registry& registry);

}  // namespace itorl::models

// Registration at load time, for architectures in their own files or in a plugin library
// (`itorl train --plugin libmine.so`). TYPE is an Actor (Critic) constructible from
// (const ModelSpec&, const OPTIONS&); OPTIONS converts to and from JSON
// (NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT) and its defaults become the config schema of
// the `actor` (`critic`) section when the config names the architecture:
//
//   ITORL_REGISTER_ACTOR("mine", MyActor, MyActorOptions);
//
// With the sizes it takes at the run-size presets (Registry::add_actor), SIZES an expression
// giving them as JSON, e.g. a function's result (a braced literal's commas would split the
// macro's arguments):
//
//   ITORL_REGISTER_ACTOR_WITH_SIZES("mine", MyActor, MyActorOptions, my_sizes());
#define ITORL_REGISTRY_CONCAT_(a, b) a##b
#define ITORL_REGISTRY_CONCAT(a, b) ITORL_REGISTRY_CONCAT_(a, b)
#define ITORL_REGISTER_ACTOR(NAME, TYPE, OPTIONS)                            \
  ITORL_REGISTER_ARCHITECTURE_(add_actor, Actor, actor, NAME, TYPE, OPTIONS, \
                               nlohmann::json::object())
#define ITORL_REGISTER_CRITIC(NAME, TYPE, OPTIONS)                              \
  ITORL_REGISTER_ARCHITECTURE_(add_critic, Critic, critic, NAME, TYPE, OPTIONS, \
                               nlohmann::json::object())
#define ITORL_REGISTER_ACTOR_WITH_SIZES(NAME, TYPE, OPTIONS, SIZES) \
  ITORL_REGISTER_ARCHITECTURE_(add_actor, Actor, actor, NAME, TYPE, OPTIONS, SIZES)
#define ITORL_REGISTER_CRITIC_WITH_SIZES(NAME, TYPE, OPTIONS, SIZES) \
  ITORL_REGISTER_ARCHITECTURE_(add_critic, Critic, critic, NAME, TYPE, OPTIONS, SIZES)
// A stacked ensemble of a registered critic: TYPE is a CriticEnsemble constructible from
// (const ModelSpec&, const OPTIONS&, int64_t members), OPTIONS the critic's.
//
//   ITORL_REGISTER_CRITIC_ENSEMBLE("mine", MyCriticEnsemble, MyCriticOptions);
#define ITORL_REGISTER_CRITIC_ENSEMBLE(NAME, TYPE, OPTIONS)                            \
  static const bool ITORL_REGISTRY_CONCAT(itorl_registered_ensemble_, __LINE__) = [] { \
    try {                                                                              \
      ::itorl::models::Registry::global().add_critic_ensemble(                         \
          NAME,                                                                        \
          [](const ::itorl::models::ModelSpec& spec, const nlohmann::json& options,    \
             int64_t members) -> std::shared_ptr<::itorl::models::CriticEnsemble> {    \
            return std::make_shared<TYPE>(spec, options.get<OPTIONS>(), members);      \
          });                                                                          \
    } catch (const std::exception& e) {                                                \
      ::itorl::models::Registry::global().report_error(e.what());                      \
    }                                                                                  \
    return true;                                                                       \
  }()
// Registration errors are reported, not thrown: an exception must not escape a static
// initialiser (or unwind through dlopen).
#define ITORL_REGISTER_ARCHITECTURE_(ADD, BASE, KIND, NAME, TYPE, OPTIONS, SIZES)       \
  static const bool ITORL_REGISTRY_CONCAT(itorl_registered_##KIND##_, __LINE__) = [] {  \
    try {                                                                               \
      ::itorl::models::Registry::global().ADD(                                          \
          NAME,                                                                         \
          [](const ::itorl::models::ModelSpec& spec,                                    \
             const nlohmann::json& options) -> std::shared_ptr<::itorl::models::BASE> { \
            return std::make_shared<TYPE>(spec, options.get<OPTIONS>());                \
          },                                                                            \
          OPTIONS{}, SIZES);                                                            \
    } catch (const std::exception& e) {                                                 \
      ::itorl::models::Registry::global().report_error(e.what());                       \
    }                                                                                   \
    return true;                                                                        \
  }()
