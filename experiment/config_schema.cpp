#include "experiment/config_schema.h"

#include <algorithm>
#include <filesystem>
#include <optional>

#include "algos/bc.h"
#include "algos/evaluator.h"
#include "algos/imitator_reward.h"
#include "algos/methods.h"
#include "algos/replay.h"
#include "algos/run_networks.h"
#include "algos/sac.h"
#include "algos/trainer.h"
#include "core/atomic_file.h"
#include "core/json_text.h"
#include "envs/registry.h"
#include "experiment/plugins.h"
#include "models/registry.h"

namespace itorl::experiment {

namespace {

constexpr int64_t kTinyEnvSteps = 60000;

// The suite a config that names none trains: the first maze task, at the paper's single-map
// sizes (a suite's preset sets its sizes; these show where a preset leaves one out).
envs::SuiteOptions default_suite() {
  envs::SuiteOptions s;
  s.name = "maze/single/noobs/coord";
  s.train_demos_per_map = 261;
  s.new_demos_per_map = 29;
  return s;
}

// What the user asked for before the schema exists: the method and architectures decide the
// schema of the `actor` and `critic` sections, and plugins must load before either is known.
// Malformed input is ignored here; the schema pass reports it with its file and key.
struct Choices {
  std::string method = "daac";
  std::string suite = default_suite().name;
  std::optional<std::string> actor, critic;  // set only if the user names one
  std::vector<std::string> plugins;
};

// `base`: the folder relative plugin paths are resolved against (the config file's).
void peek_value(Choices& c, const std::string& key, const nlohmann::json& v,
                const std::filesystem::path& base = std::filesystem::current_path()) {
  if (key == "method" && v.is_string()) c.method = v.get<std::string>();
  if (key == "suite.name" && v.is_string()) c.suite = v.get<std::string>();
  if (key == "actor.arch" && v.is_string()) c.actor = v.get<std::string>();
  if (key == "critic.arch" && v.is_string()) c.critic = v.get<std::string>();
  if (key == "plugins" && v.is_array()) {
    c.plugins.clear();
    for (const auto& p : v)
      if (p.is_string())
        c.plugins.push_back(
            std::filesystem::absolute(base / p.get<std::string>()).lexically_normal().string());
  }
}

Choices peek(const std::string& config_file, const std::vector<std::string>& sets) {
  Choices c;
  if (!config_file.empty()) {
    // A file that cannot be read or parsed is peeked as empty: loading it says what is wrong.
    nlohmann::json j;
    try {
      j = core::parse_json_or_discarded(core::read_file(config_file));
    } catch (const core::Error&) {
    }
    if (j.is_object()) {
      if (j.contains("method")) peek_value(c, "method", j["method"]);
      if (j.contains("plugins"))
        peek_value(c, "plugins", j["plugins"], std::filesystem::path(config_file).parent_path());
      if (j.contains("suite") && j["suite"].is_object() && j["suite"].contains("name"))
        peek_value(c, "suite.name", j["suite"]["name"]);
      for (const char* section : {"actor", "critic"})
        if (j.contains(section) && j[section].is_object() && j[section].contains("arch"))
          peek_value(c, std::string(section) + ".arch", j[section]["arch"]);
    }
  }
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos) continue;
    const std::string key = s.substr(0, eq), text = s.substr(eq + 1);
    nlohmann::json v = core::parse_json_or_discarded(text);
    if (v.is_discarded()) v = text;
    peek_value(c, key, v);
  }
  return c;
}

nlohmann::json section(const std::string& arch, const nlohmann::json& defaults) {
  nlohmann::json out = defaults;
  out["arch"] = arch;
  return out;
}

// The actor section: its architecture's options and the framework's own (any architecture).
nlohmann::json actor_section(const std::string& arch, const nlohmann::json& defaults) {
  nlohmann::json out = section(arch, defaults);
  if (!arch.empty()) out["action_scale"] = 1.0;  // algos::action_scale
  return out;
}

// The critic section: its architecture's options and the framework's own (any architecture).
nlohmann::json critic_section(const std::string& arch, const nlohmann::json& defaults) {
  nlohmann::json out = section(arch, defaults);
  if (!arch.empty()) out["privileged"] = false;  // algos::privileged_critic
  return out;
}

}  // namespace

nlohmann::json config_defaults(const std::string& method_name,
                               const std::optional<std::string>& actor_arch,
                               const std::optional<std::string>& critic_arch,
                               const std::string& suite) {
  const algos::Method& m = algos::method(method_name);
  const std::string actor = actor_arch.value_or(m.actor);
  const std::string critic = critic_arch.value_or(m.critic);
  const auto& registry = models::Registry::global();
  nlohmann::json actor_defaults, critic_defaults = nlohmann::json::object();
  if (actor.empty()) {
    actor_defaults = nlohmann::json::object();  // track: no networks
  } else {
    try {
      actor_defaults = registry.actor_defaults(actor);
    } catch (const core::Error& e) {
      throw core::Error("", "actor.arch", e.message());
    }
  }
  if (!critic.empty()) try {
      critic_defaults = registry.critic_defaults(critic);
    } catch (const core::Error& e) {
      throw core::Error("", "critic.arch", e.message());
    }
  const envs::Domain& domain = envs::SuiteRegistry::global().domain_of(suite);
  nlohmann::json defaults = {
      {"seed", 0},     // every random draw derives from it (core::Rng::split)
      {"threads", 1},  // worker threads: env stepping and torch's intra-op work
      {"ranks", 1},    // data-parallel processes (itorl train --ranks N)
      {"method", m.name},
      {"plugins", nlohmann::json::array()},  // shared libraries of architectures
      {"demos", ""},  // a demo file to train on; "": generate the suite's demos from seed
      {"suite", default_suite()},
      {"actor", actor_section(actor, actor_defaults)},
      {"critic", critic_section(critic, critic_defaults)},
      {"sac", algos::SacOptions{}},
      {"bc", algos::BcOptions{}},
      {"reward", algos::RewardOptions{}},
      {"normalize", algos::NormalizeOptions{}},
      {"replay", algos::ReplayOptions{}},
      {"train", algos::TrainOptions{}},
      {"eval", algos::EvalOptions{}},
      {"track", algos::TrackOptions{}}};
  defaults["suite"]["name"] = suite;
  defaults[domain.name] = domain.defaults;  // the suite's domain section, e.g. "maze"
  return defaults;
}

nlohmann::json config_ranges() {
  // Intervals (core::Config::set_ranges) for the framework's numeric keys: the top level's here,
  // each section's beside its defaults (its options struct's ranges()). The domain sections and
  // the architectures check their own options when built (check_config).
  return {{"seed", "[0, 1.8446744073709552e19]"},
          {"threads", "[1, 1024]"},
          {"ranks", "[1, 4096]"},
          {"suite", envs::SuiteOptions::ranges()},
          {"sac", algos::SacOptions::ranges()},
          {"bc", algos::BcOptions::ranges()},
          {"reward", algos::RewardOptions::ranges()},
          {"normalize", algos::NormalizeOptions::ranges()},
          {"replay", algos::ReplayOptions::ranges()},
          {"train", algos::TrainOptions::ranges()},
          {"eval", algos::EvalOptions::ranges()}};
}

const std::vector<RunSize>& run_sizes() {
  // tiny: a deterministic budget of env steps a minute of one core covers on the slowest
  // built-in suite (benchmarks/preset_times.sh), evaluated four times. small: the quickstart's
  // recipe for the reduced networks, 15 minutes of training.
  static const std::vector<RunSize> sizes = {
      {"tiny",
       "about a minute",
       {{"train",
         {{"env_steps", kTinyEnvSteps},
          {"warmup_steps", 1000},
          {"eval_every", kTinyEnvSteps / 4},
          {"checkpoint_every", 0}}},
        {"eval", {{"episodes", 20}}}}},
      {"small",
       "about 15 minutes",
       {{"train",
         {{"env_steps", 2000000},
          {"max_minutes", 15},
          {"updates_per_collect", 2},
          {"eval_every", 10000},
          {"checkpoint_every", 20000}}},
        {"eval", {{"episodes", 50}}},
        {"sac", {{"actor_lr", 1e-4}, {"critic_lr", 1e-4}, {"alpha_lr", 1e-4}}}}}};
  return sizes;
}

const RunSize* run_size(const std::string& preset) {
  for (const auto& s : run_sizes())
    if (s.preset == preset) return &s;
  return nullptr;
}

void refuse_unchosen_run_size(const core::Config& config, const std::vector<std::string>& sets,
                              const std::function<std::string(const std::string&)>& set_preset,
                              const std::string& or_file) {
  const auto preset = config.get<std::string>("suite.preset");
  if (run_size(preset)) return;
  for (const auto& s : sets)
    if (s.rfind("suite.preset=", 0) == 0) return;  // asked for, whatever its size
  const auto suite = config.get<std::string>("suite.name");
  const auto& presets = envs::SuiteRegistry::global().domain_of(suite).presets;
  std::vector<std::string> offers;  // the smallest run first
  for (const auto& size : run_sizes())
    if (std::find(presets.begin(), presets.end(), size.preset) != presets.end())
      offers.push_back(set_preset(size.preset) + " (" + size.duration + " on one core)");
  offers.push_back(or_file);
  offers.push_back(set_preset(preset) + " to run it anyway");
  std::string give;
  for (size_t i = 0; i < offers.size(); ++i)
    give += (i == 0 ? "" : i + 1 == offers.size() ? ", or " : ", ") + offers[i];
  throw core::Error("", "train",
                    "neither a config file nor suite.preset: the defaults would train " +
                        config.get<std::string>("method") + " on " + suite + " at preset " +
                        preset + " (its networks and " +
                        std::to_string(config.get<int64_t>("train.env_steps")) +
                        " env steps: hours on one core). Give " + give);
}

nlohmann::json run_size_overlay(const std::string& preset, const std::string& actor_arch,
                                const std::string& critic_arch) {
  const RunSize* size = run_size(preset);
  if (!size) return nlohmann::json::object();
  nlohmann::json out = size->overlay;
  const auto& registry = models::Registry::global();
  if (!actor_arch.empty()) out["actor"] = registry.actor_size(actor_arch, preset);
  if (!critic_arch.empty()) out["critic"] = registry.critic_size(critic_arch, preset);
  return out;
}

void check_config(const core::Config& config) {
  const nlohmann::json& v = config.values();
  // The suite and its domain section: the suite validates both when it is made.
  const auto suite = envs::make_suite(v);
  algos::validate(v.at("reward").get<algos::RewardOptions>());
  algos::validate(v.at("sac").get<algos::SacOptions>());
  algos::validate(v.at("track").get<algos::TrackOptions>());
  algos::validate(v.at("normalize").get<algos::NormalizeOptions>());
  if (!v.at("demos").get<std::string>().empty()) return;  // dimensions from the file, at start
  const envs::EnvSpec& spec = suite->spec();
  algos::check_networks(v, spec.observation_dim, spec.action_dim, spec.task_param_dim,
                        spec.feature_dim);
}

namespace {
core::Config load(const std::string& config_file, const std::vector<std::string>& sets,
                  const std::vector<std::string>& plugins, bool presets) {
  Choices choices = peek(config_file, sets);
  for (const auto& p : plugins) {
    // Absolute, so the run's config.json finds the plugin from any working directory.
    const std::string path = std::filesystem::absolute(p).lexically_normal().string();
    if (std::find(choices.plugins.begin(), choices.plugins.end(), path) == choices.plugins.end())
      choices.plugins.push_back(path);
  }
  for (const auto& plugin : choices.plugins) load_plugin(plugin);
  const algos::Method& m = algos::method(choices.method);
  // A method's own architectures unless the config names others; a method without a critic
  // (BC) keeps an empty critic section unless one is named. The suite's domain adds its section.
  core::Config config(config_defaults(m.name, choices.actor, choices.critic, choices.suite));
  config.set_ranges(config_ranges());
  for (const auto& [from, to] : envs::SuiteRegistry::global().domain_of(choices.suite).renamed_keys)
    config.rename_key(from, to);
  // A key of a network the method does not have is named as such, not as a typo.
  const std::string critic = choices.critic.value_or(m.critic);
  const std::string actor = choices.actor.value_or(m.actor);
  try {
    if (!config_file.empty()) config.merge_file(config_file);
    for (const auto& s : sets) config.set(s);
  } catch (const core::Error& e) {
    const auto in = [&](const char* section) {
      return e.field().rfind(std::string(section) + ".", 0) == 0 &&
             e.field() != std::string(section) + ".arch";
    };
    if ((critic.empty() && in("critic")) || (actor.empty() && in("actor")))
      throw core::Error(e.file(), e.field(),
                        "method " + m.name + " has no " + (in("critic") ? "critic" : "networks") +
                            " (" +
                            (m.algorithm == "none" ? "it learns nothing"
                             : m.algorithm == "bc" ? "it learns by behaviour cloning"
                                                   : m.algorithm) +
                            "): leave out " + (in("critic") ? "critic" : "actor") + ".*");
    throw;
  }
  // Absolute paths in the resolved config, so the run finds its plugins from any folder.
  if (!choices.plugins.empty()) config.merge({{"plugins", choices.plugins}}, "plugins");
  // A relative `demos` is relative to the folder of the config file that names it, as plugins
  // are, or to the working folder when --set names it; config.json records it absolute.
  if (const auto demos = config.get<std::string>("demos");
      !demos.empty() && std::filesystem::path(demos).is_relative()) {
    const bool from_set = std::any_of(
        sets.begin(), sets.end(), [](const std::string& s) { return s.rfind("demos=", 0) == 0; });
    const std::filesystem::path base = from_set || config_file.empty()
                                           ? std::filesystem::current_path()
                                           : std::filesystem::absolute(config_file).parent_path();
    config.merge({{"demos", (base / demos).lexically_normal().string()}}, "demos");
  }
  const auto name = config.get<std::string>("suite.name");
  if (presets) {
    if (config.get<std::string>("suite.preset").empty())  // the domain's first (default) preset
      config.apply_preset(
          {{"suite", {{"preset", envs::SuiteRegistry::global().domain_of(name).presets.front()}}}},
          "the default preset");
    const auto preset = config.get<std::string>("suite.preset");
    // The run's size first (networks, budget), then the suite's data at that size (a domain
    // may set its own budget), then the method's settings.
    config.apply_preset(run_size_overlay(preset, actor, critic), "run size " + preset);
    config.apply_preset(envs::suite_preset(name, preset), "preset " + preset + " of " + name);
    // The method's settings last, over the domain's: plain SAC's unscaled reward beats a
    // domain's R_Itor scale. Neither overrides what the user set.
    config.apply_preset(m.preset, "method " + m.name);
  }
  if (config.get<int>("threads") < 1) throw core::Error("", "threads", "must be at least 1");
  if (config.get<int>("ranks") < 1) throw core::Error("", "ranks", "must be at least 1");
  return config;
}
}  // namespace

core::Config load_config(const std::string& config_file, const std::vector<std::string>& sets,
                         const std::vector<std::string>& plugins) {
  return load(config_file, sets, plugins, /*presets=*/true);
}

core::Config load_run_config(const std::string& run_config, const std::vector<std::string>& sets,
                             const std::vector<std::string>& plugins) {
  return load(run_config, sets, plugins, /*presets=*/false);
}

}  // namespace itorl::experiment
