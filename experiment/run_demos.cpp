#include "experiment/run_demos.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "algos/policy_file.h"
#include "core/atomic_file.h"
#include "core/config.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "core/json_text.h"
#include "core/progress.h"
#include "envs/registry.h"
#include "experiment/run_policy.h"
#include "experiment/services.h"

namespace itorl::experiment {
namespace fs = std::filesystem;

void record_provenance(core::DemoSet& set, const core::Config& config) {
  set.spec.provenance = {{"seed", config.get<uint64_t>("seed")}, {"suite", config.at("suite")}};
}

void take_from_demo_file(core::Config& config, const core::DemoSet& demos, const std::string& file,
                         bool show) {
  const auto suite = config.get<std::string>("suite.name");
  if (demos.spec.suite != suite)
    throw core::Error(file, "suite.name",
                      "the file holds " + demos.spec.suite + " demos, but suite.name is " + suite +
                          (config.user_set("suite.name") ? "" : " (the default)") +
                          ": set suite.name=" + demos.spec.suite +
                          ", or leave out demos to generate " + suite + "'s own");
  // The sizes, counted: maps and demos per map of each split (per-map counts rounded down).
  std::set<int> train_maps, new_maps;
  int train = 0, new_demo = 0, new_map = 0;
  for (const core::Demo& d : demos.demos) {
    if (d.task.split == core::kSplitTrain) ++train, train_maps.insert(d.task.map_id);
    if (d.task.split == core::kSplitNewDemo) ++new_demo;
    if (d.task.split == core::kSplitNewMap) ++new_map, new_maps.insert(d.task.map_id);
  }
  const int maps = std::max<int>(1, static_cast<int>(train_maps.size()));
  const int n_new_maps = static_cast<int>(new_maps.size());
  const nlohmann::json sizes = {{"maps", maps},
                                {"train_demos_per_map", train / maps},
                                {"new_demos_per_map", new_demo / maps},
                                {"new_maps", n_new_maps},
                                {"new_map_demos", n_new_maps > 0 ? new_map / n_new_maps : 0}};
  std::string changed;
  nlohmann::json patch = {{"suite", sizes}};
  for (const auto& [key, value] : sizes.items())
    if (config.values()["suite"][key] != value)
      changed += " suite." + key + " " + config.values()["suite"][key].dump() + " -> " +
                 value.dump() + ";";
  // The domain's section: the options the file's env is rebuilt with, for the keys this
  // version knows. So a key the file lacks, written before the key existed, takes the default
  // whatever the config set, down to a key inside an object (maze.obstacle.extent).
  const envs::Domain& domain = envs::SuiteRegistry::global().domain_of(suite);
  const std::string& section = domain.name;
  if (config.values().contains(section)) {
    const nlohmann::json& recorded =
        demos.spec.env_options.is_object() ? demos.spec.env_options : nlohmann::json::object();
    const nlohmann::json rebuilt = envs::rebuilt_env_options(domain, demos.spec);
    const nlohmann::json& current = config.values()[section];
    nlohmann::json options = nlohmann::json::object();
    for (const auto& item : current.items())
      if (rebuilt.contains(item.key())) options[item.key()] = rebuilt.at(item.key());
    const nlohmann::json now = current.flatten(), then = options.flatten(),
                         in_file = recorded.flatten();
    for (const auto& [pointer, value] : then.items()) {
      if (!now.contains(pointer) || now[pointer] == value) continue;
      std::string key = pointer.substr(1);  // "/obstacle/extent" -> "obstacle.extent"
      std::replace(key.begin(), key.end(), '/', '.');
      changed +=
          " " + section + "." + key + " " + now[pointer].dump() + " -> " + value.dump() +
          (in_file.contains(pointer) ? ""
                                     : " (the file predates the key: its env has the default)") +
          ";";
    }
    patch[section] = options;
  }
  config.merge(patch, file);
  if (show && !changed.empty()) {
    changed.pop_back();
    std::printf("demos from %s: the run's config takes the file's%s\n", file.c_str(),
                changed.c_str());
  }
}

std::shared_ptr<core::DemoSet> make_run_demos(const core::Config& config, bool show_progress,
                                              std::shared_ptr<core::DemoSet> from_file) {
  if (from_file) return from_file;
  wire_services();  // a domain that records its demos with a trained policy (control/pusher)
  const auto suite = envs::make_suite(config.values());
  std::shared_ptr<core::DemoSet> set;
  if (!show_progress) {
    set = std::make_shared<core::DemoSet>(suite->generate(config.get<uint64_t>("seed"), nullptr));
  } else {
    core::Progress progress("demos " + suite->name(), 0, "demos", 2.0);
    set = std::make_shared<core::DemoSet>(suite->generate(config.get<uint64_t>("seed"), &progress));
    progress.finish();
  }
  record_provenance(*set, config);
  return set;
}

// A trained run's demos: its demos.h5; or, in a run folder without one (a suite's committed
// runs keep none: .gitignore), the demos made again as `itorl train` made them: generated from
// the config's suite and seed, or read from the demo file its config names. Those are checked
// against the digest its kept policy records (policy/, if kept) and written to <run>/demos.h5
// for the next command.
core::DemoSet run_demo_set(const std::string& run, const core::Config& config) {
  const std::string file = run + "/demos.h5";
  if (fs::exists(file)) return core::read_demo_file(file);
  // An exported policy folder: its demos are made again from the config it records, checked
  // against its digest, and not written into the folder (it stays two small files).
  const bool policy_only = is_policy_only(run);
  if (!fs::exists(run + "/config.json") && !policy_only)
    throw core::Error(file, "",
                      "missing, and " + run +
                          " has no config.json: neither a run folder nor a policy folder "
                          "(policy.json, policy.pt)");
  const std::string named = config.get<std::string>("demos");
  std::shared_ptr<core::DemoSet> from_file;
  if (!named.empty()) {
    if (!fs::exists(named))
      throw core::Error(file, "",
                        "missing, and so is the demo file the run trained on (config.json's "
                        "demos: " +
                            named + ")");
    std::printf("%s has no demos.h5: reading them again from %s (config.json's demos)\n",
                run.c_str(), named.c_str());
    from_file = std::make_shared<core::DemoSet>(core::read_demo_file(named));
  } else {
    std::printf(
        "%s has no demos.h5 (%s): generating them again from its %s (suite %s, preset %s, "
        "seed %llu)\n",
        run.c_str(),
        policy_only ? "a policy folder keeps none" : "a suite's committed runs keep none",
        policy_only ? "policy.json's config" : "config.json",
        config.get<std::string>("suite.name").c_str(),
        config.get<std::string>("suite.preset").c_str(),
        static_cast<unsigned long long>(config.get<uint64_t>("seed")));
  }
  std::fflush(stdout);
  const auto set = make_run_demos(config, true, from_file);
  const std::string digest = core::demo_digest(*set);
  const std::string policy_file =
      (policy_only ? run : algos::kept_policy_folder(run)) + "/policy.json";
  std::string checked = "no kept policy to check them against";
  if (fs::exists(policy_file)) {
    const nlohmann::json policy = core::read_json_file(policy_file);
    const nlohmann::json recorded = policy.contains("policy") && policy["policy"].is_object()
                                        ? policy["policy"].value("demos_digest", nlohmann::json())
                                        : nlohmann::json();
    if (recorded.is_string() && recorded.get<std::string>() != digest)
      throw core::Error(
          policy_file, "policy.demos_digest",
          "the run trained on demos of digest " + recorded.get<std::string>() +
              ", but those made again from its config have digest " + digest +
              ": this build does not make the same demos (a changed expert, env or preset?). "
              "Evaluate the run where it was trained, or train it again");
    if (recorded.is_string()) checked = "as the kept policy records";
  }
  if (!policy_only) try {
      core::write_demo_file(file, *set);
    } catch (const core::Error& e) {
      std::printf("note: not kept (%s)\n", e.what());
    }
  std::printf("demos: %zu, digest %s (%s)\n", set->demos.size(), digest.c_str(), checked.c_str());
  return *set;
}

core::DemoSet demos_for_run(const std::string& run, const core::DemoSet& own,
                            const std::string& file) {
  core::DemoSet set = core::read_demo_file(file);
  const std::string run_file = run + "/demos.h5";
  const auto& a = own.spec;
  const auto& b = set.spec;
  const auto& registry = envs::SuiteRegistry::global();
  const auto refuse = [&](const std::string& what) {
    throw core::Error(
        file, "--demos",
        "does not fit the run " + run + ": " + what + " (the run's demos: " + run_file + ")");
  };
  if (registry.domain_of(a.suite).name != registry.domain_of(b.suite).name)
    refuse("its suite " + b.suite + " is of another domain than the run's " + a.suite);
  const std::pair<const char*, std::pair<int, int>> dims[] = {
      {"observation_dim", {a.observation_dim, b.observation_dim}},
      {"action_dim", {a.action_dim, b.action_dim}},
      {"task_param_dim", {a.task_param_dim, b.task_param_dim}}};
  for (const auto& [name, d] : dims)
    if (d.first != d.second)
      refuse(std::string(name) + " " + std::to_string(d.second) + ", the run's " +
             std::to_string(d.first));
  // The features are R_Itor's space: no actor reads them, and the env is rebuilt from the file,
  // so its features and the demos' agree (`track` looks them up in both). A run evaluates on
  // either of Reacher's layouts.
  std::string differ;
  if (a.feature_dim != b.feature_dim)
    differ += " features " + std::to_string(b.feature_dim) +
              " (run: " + std::to_string(a.feature_dim) + ")";
  if (a.env_options.is_object() && b.env_options.is_object())
    for (const auto& [key, value] : b.env_options.items())
      if (a.env_options.contains(key) && a.env_options[key] != value)
        differ += " " + key + " " + value.dump() + " (run: " + a.env_options[key].dump() + ")";
  if (a.suite != b.suite || !differ.empty())
    std::printf("note: %s holds %s demos%s%s\n", file.c_str(), b.suite.c_str(),
                a.suite != b.suite ? (", the run trained on " + a.suite).c_str() : "",
                differ.empty() ? "" : ("; env options differ:" + differ).c_str());
  return set;
}

}  // namespace itorl::experiment
