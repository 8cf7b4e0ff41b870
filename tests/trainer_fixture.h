#pragma once
// Shared by the trainer tests: a tiny training (suite preset tiny, 16-wide networks, 4 envs)
// whose config a test extends, its demos, and metrics rows without the columns that measure time.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/demo.h"
#include "core/metrics.h"
#include "envs/registry.h"
#include "experiment/config_schema.h"

namespace itorl::testing {

// The --set keys of the tiny training: train.env_steps `env_steps`, then `extra`.
inline std::vector<std::string> tiny_train_sets(int64_t env_steps,
                                                std::vector<std::string> extra = {}) {
  std::vector<std::string> sets{"suite.preset=tiny",      "threads=1",
                                "train.envs=4",           "train.warmup_steps=40",
                                "train.eval_every=80",    "train.checkpoint_every=0",
                                "eval.episodes=3",        "eval.envs=3",
                                "actor.embed=16",         "actor.heads=2",
                                "actor.encoder_layers=1", "actor.cross_layers=1",
                                "actor.feed_forward=16",  "critic.embed=16",
                                "critic.heads=2",         "critic.encoder_layers=1",
                                "critic.cross_layers=1",  "critic.feed_forward=16",
                                "critic.hidden=16",       "sac.batch_size=40",
                                "replay.min_per_demo=64"};
  sets.push_back("train.env_steps=" + std::to_string(env_steps));
  for (auto& e : extra) sets.push_back(e);
  return sets;
}

inline nlohmann::json tiny_train_config(int64_t env_steps, std::vector<std::string> extra = {}) {
  return experiment::load_config("", tiny_train_sets(env_steps, std::move(extra))).values();
}

inline std::shared_ptr<core::DemoSet> config_demos(const nlohmann::json& c) {
  const auto suite = envs::make_suite(c);
  return std::make_shared<core::DemoSet>(suite->generate(c.at("seed").get<uint64_t>(), nullptr));
}

// The metrics without the columns that measure time.
inline std::vector<std::vector<double>> comparable_metrics(const std::string& path) {
  const auto t = core::read_metrics_csv(path);
  std::vector<std::vector<double>> out;
  for (const auto& row : t.rows) {
    std::vector<double> kept;
    for (size_t c = 0; c < t.columns.size(); ++c)
      if (t.columns[c].find("_per_s") == std::string::npos && t.columns[c] != "elapsed_s")
        kept.push_back(row[c]);
    out.push_back(kept);
  }
  return out;
}

}  // namespace itorl::testing
