#include "algos/policy_file.h"

#include <torch/torch.h>

#include <filesystem>

#include "algos/checkpoint.h"
#include "algos/run_networks.h"
#include "core/atomic_file.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "core/json_text.h"
#include "core/plugin.h"
#include "models/registry.h"

namespace fs = std::filesystem;

namespace itorl::algos {
namespace {

nlohmann::json read_json(const std::string& path, const std::string& what) {
  if (!fs::exists(path)) throw core::Error(path, "", "missing: " + what);
  const std::string text = core::read_file(path);
  try {
    return core::parse_json(text, path);
  } catch (const core::Error& e) {
    throw core::Error(path, "", "not valid JSON (" + what + "): " + e.message());
  }
}

int64_t dim(const nlohmann::json& policy, const std::string& file, const char* key) {
  if (!policy.contains(key) || !policy[key].is_number_integer() || policy[key].get<int64_t>() < 0)
    throw core::Error(file, std::string("policy.") + key, "expected a non-negative integer");
  return policy[key].get<int64_t>();
}

}  // namespace

bool is_policy_folder(const std::string& folder) { return fs::exists(folder + "/policy.json"); }

std::string kept_policy_folder(const std::string& run) { return run + "/policy"; }

void export_policy(const std::string& run, const std::string& out) {
  if (is_policy_folder(run))
    throw core::Error(run, "--run", "is already an exported policy (policy.json), not a run");
  const std::string config_file = run + "/config.json";
  const nlohmann::json config = read_json(config_file, "the run's config");
  const std::string checkpoint = run + "/checkpoints/latest.pt";
  if (!fs::exists(checkpoint))
    throw core::Error(checkpoint, "", "missing: the run has no checkpoint to export yet");
  if (fs::exists(out) && !(fs::is_directory(out) && fs::is_empty(out)))
    throw core::Error(out, "--out", "exists and is not an empty folder: choose another");

  const core::DemoSet demos = core::read_demo_file(run + "/demos.h5");
  const std::shared_ptr<models::Actor> actor = make_run_actor(config, demos);
  load_actor(checkpoint, *actor);
  int64_t env_steps = -1;
  try {
    torch::serialize::InputArchive archive;
    std::string payload;
    read_archive(checkpoint, archive, payload);
    torch::Tensor counters;
    if (archive.try_read("trainer/counters", counters)) env_steps = counters[0].item<int64_t>();
  } catch (const std::exception&) {
    // load_actor read the same file: only the counters are missing (recorded as -1)
  }

  write_policy(*actor, config, model_spec(demos, config), env_steps,
               fs::absolute(run).lexically_normal().string(), out,
               {{"demos_digest", core::demo_digest(demos)}});
}

namespace {

// Module::save, with every tensor in storage of its own. A trained actor's parameters are views
// of one flat buffer that holds the critics' too (FlatParameters), and an actor loaded from a
// checkpoint views the storage it was read into: saved as they are, each view writes the whole
// storage: 3.4 times the actor's own numbers at dn_small_60's sizes (2289 kB for 674 kB).
void save_compact(const torch::nn::Module& module, torch::serialize::OutputArchive& archive) {
  for (const auto& p : module.named_parameters(/*recurse=*/false)) {
    torch::Tensor own = p.value().detach().clone();
    own.set_requires_grad(p.value().requires_grad());
    archive.write(p.key(), own);
  }
  for (const auto& b : module.named_buffers(/*recurse=*/false))
    archive.write(b.key(), b.value().detach().clone(), /*is_buffer=*/true);
  for (const auto& child : module.named_children())
    if (child.value()->is_serializable()) {
      torch::serialize::OutputArchive sub;
      save_compact(*child.value(), sub);
      archive.write(child.key(), sub);
    }
}

}  // namespace

void write_policy(const models::Actor& actor, const nlohmann::json& config,
                  const models::ModelSpec& spec, int64_t env_steps, const std::string& from,
                  const std::string& out, const nlohmann::json& extra) {
  nlohmann::json policy = config;
  policy["policy"] = {{"observation_dim", spec.observation_dim},
                      {"action_dim", spec.action_dim},
                      {"task_param_dim", spec.task_param_dim},
                      {"env_steps", env_steps},
                      {"from", from}};
  for (const auto& [key, value] : extra.items()) policy["policy"][key] = value;
  fs::create_directories(out);
  save_archive(out + "/policy.pt", [&](torch::serialize::OutputArchive& archive) {
    torch::serialize::OutputArchive sub;
    save_compact(actor, sub);
    archive.write("actor", sub);
  });
  core::write_file_atomic(out + "/policy.json", policy.dump(2) + "\n");
}

namespace {

// The plug-in libraries a config records (absolute paths), loaded before its networks are built.
void open_plugins(const nlohmann::json& config, const std::string& file) {
  if (!config.contains("plugins") || !config["plugins"].is_array()) return;
  for (const auto& p : config["plugins"]) {
    if (!p.is_string()) throw core::Error(file, "plugins", "expected paths of shared libraries");
    try {
      core::open_library(p.get<std::string>());
    } catch (const core::Error& e) {
      throw core::Error(file, "plugins", e.what());
    }
  }
}

}  // namespace

LoadedPolicy load_policy(const std::string& folder) {
  LoadedPolicy p;
  if (!is_policy_folder(folder)) {  // a run folder
    p.config_file = folder + "/config.json";
    p.config = read_json(p.config_file, "a run's config.json or a policy's policy.json");
    const std::string checkpoint = folder + "/checkpoints/latest.pt";
    if (!fs::exists(checkpoint)) {
      // A committed run keeps its policy, not its checkpoints (nor its demos).
      const std::string kept = kept_policy_folder(folder);
      if (is_policy_folder(kept)) return load_policy(kept);
      throw core::Error(checkpoint, "",
                        "no checkpoint yet (the run has not written its first), and no kept "
                        "policy (" +
                            kept + ": `itorl suite` keeps one with the study's keep_policy)");
    }
    open_plugins(p.config, p.config_file);
    const core::DemoSet demos = core::read_demo_file(folder + "/demos.h5");
    p.actor = make_run_actor(p.config, demos);
    p.env_steps = load_actor(checkpoint, *p.actor);
    p.observation_dim = demos.spec.observation_dim;
    p.action_dim = demos.spec.action_dim;
    return p;
  }
  p.config_file = folder + "/policy.json";
  const std::string& file = p.config_file;
  p.config = read_json(file, "the policy's description");
  open_plugins(p.config, file);
  if (!p.config.contains("policy") || !p.config["policy"].is_object())
    throw core::Error(file, "policy", "missing (written by itorl export)");
  if (!p.config.contains("actor") || !p.config["actor"].is_object())
    throw core::Error(file, "actor", "missing: the actor's architecture and options");
  const nlohmann::json& section = p.config["policy"];
  models::ModelSpec spec;
  spec.observation_dim = dim(section, file, "observation_dim");
  spec.action_dim = dim(section, file, "action_dim");
  spec.task_param_dim = dim(section, file, "task_param_dim");
  // Placeholders: the normaliser's buffers are loaded from policy.pt with their shapes checked.
  spec.observation_mean.assign(static_cast<size_t>(spec.observation_dim), 0.0f);
  spec.observation_std.assign(static_cast<size_t>(spec.observation_dim), 1.0f);
  try {
    p.actor = models::Registry::global().make_actor(arch(p.config, "actor"), spec,
                                                    arch_options(p.config, "actor"));
  } catch (const core::Error& e) {
    throw core::Error(file, "actor" + (e.field().empty() ? "" : "." + e.field()), e.message());
  }
  load_actor(folder + "/policy.pt", *p.actor);
  if (section.contains("env_steps") && section["env_steps"].is_number_integer())
    p.env_steps = section["env_steps"].get<int64_t>();
  p.observation_dim = spec.observation_dim;
  p.action_dim = spec.action_dim;
  return p;
}

}  // namespace itorl::algos
