#pragma once
// models::Registry: architectures by name, so a config picks them and new ones plug in without
// touching the framework.

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "models/networks.h"

namespace itorl::models {

using ActorFactory =
    std::function<std::shared_ptr<Actor>(const ModelSpec&, const nlohmann::json& options)>;
using CriticFactory =
    std::function<std::shared_ptr<Critic>(const ModelSpec&, const nlohmann::json& options)>;

/// Name → factory, with each architecture's default options (its config schema). The global
/// registry holds the built-in architectures; not thread-safe while being modified.
class Registry {
 public:
  /// The process-wide registry, with the built-in architectures ("da") registered.
  static Registry& global();

  void add_actor(const std::string& name, ActorFactory factory, nlohmann::json defaults);
  void add_critic(const std::string& name, CriticFactory factory, nlohmann::json defaults);
  /// Builds actor `name`; options are merged over its defaults. An Error lists the known names.
  std::shared_ptr<Actor> make_actor(const std::string& name, const ModelSpec& spec,
                                    const nlohmann::json& options) const;
  std::shared_ptr<Critic> make_critic(const std::string& name, const ModelSpec& spec,
                                      const nlohmann::json& options) const;
  const nlohmann::json& actor_defaults(const std::string& name) const;
  const nlohmann::json& critic_defaults(const std::string& name) const;
  std::vector<std::string> actor_names() const;
  std::vector<std::string> critic_names() const;

 private:
  std::map<std::string, std::pair<ActorFactory, nlohmann::json>> actors_;
  std::map<std::string, std::pair<CriticFactory, nlohmann::json>> critics_;
};

/// Registers the DA actor and critic under "da" (called by Registry::global()).
void register_da_networks(Registry& registry);

}  // namespace itorl::models
