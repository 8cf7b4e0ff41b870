// algos::Trainer, what a run records: each evaluation (eval/<env_steps>.json), its metrics.csv row
// and event-stream scalars, best/ (train.keep_best), the streams' start, the finite checks.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <thread>
#include <vector>

#include "algos/bc.h"
#include "algos/collector.h"
#include "algos/methods.h"
#include "algos/policy.h"
#include "algos/policy_file.h"
#include "algos/process_group.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/failpoint.h"
#include "core/json_text.h"
#include "core/metrics.h"
#include "core/progress.h"
#include "core/rng.h"
#include "core/tfevents.h"
#include "envs/registry.h"
#include "models/flop_counter.h"
#include "models/registry.h"

#include "algos/trainer_state.h"

namespace itorl::algos {
namespace fs = std::filesystem;

std::string tensorboard_tag(const std::string& column, const std::string& algorithm) {
  const auto ends_with = [&](const std::string& tail) {
    return column.size() > tail.size() &&
           column.compare(column.size() - tail.size(), tail.size(), tail) == 0;
  };
  if (column.rfind("success_", 0) == 0) return "eval/" + column.substr(8);
  if (ends_with("_loss")) return "loss/" + column.substr(0, column.size() - 5);
  if (column == "env_steps_per_s" || column == "updates_per_s") return "speed/" + column;
  if (column == "train_success") return "train/success";
  if (column == "updates" || column == "episodes" || column == "elapsed_s")
    return "train/" + column;
  return algorithm + "/" + column;
}

namespace {

// min, max, mean and the count of non-finite entries of a batch tensor, for nonfinite.json.
nlohmann::json tensor_summary(const torch::Tensor& t) {
  if (!t.defined() || t.numel() == 0) return nullptr;
  const torch::Tensor x = t.to(torch::kFloat64);
  const torch::Tensor finite = torch::isfinite(x);
  const torch::Tensor values = x.masked_select(finite);
  nlohmann::json j = {{"shape", t.sizes().vec()}, {"nonfinite", (~finite).sum().item<int64_t>()}};
  if (values.numel() > 0) {
    j["min"] = values.min().item<double>();
    j["max"] = values.max().item<double>();
    j["mean"] = values.mean().item<double>();
  }
  return j;
}

// True if every entry of `t` is finite: one reduction (a sum is finite only if every term is,
// short of an overflow no healthy network comes near).
bool all_finite(const torch::Tensor& t) {
  return !t.defined() || t.numel() == 0 || std::isfinite(t.sum().item<double>());
}

}  // namespace

void Trainer::State::check_finite(const std::map<std::string, double>& stats, const Batch& batch,
                                  bool after_step) {
  torch::NoGradGuard no_grad;
  std::string what;
  const std::vector<Algorithm::Section> sections = algo->sections();
  if (!after_step) {
    for (const auto& [key, value] : stats)
      if (!std::isfinite(value)) {
        what = "the loss statistic " + key + " is " + (std::isnan(value) ? "NaN" : "infinite");
        break;
      }
    // One reduction over the whole gradient buffer; the sections only to name the culprit.
    const torch::Tensor grads = algo->gradient_buffer();
    if (what.empty() && !(grads.defined() && all_finite(grads)))
      for (const auto& sec : sections)
        if (!all_finite(sec.grads)) {
          what = "a gradient of the " + sec.name + " is not finite";
          break;
        }
    if (what.empty() && grads.defined() && !all_finite(grads)) what = "a gradient is not finite";
  } else {
    for (const auto& sec : sections)
      if (!all_finite(sec.values)) {
        what = "a parameter of the " + sec.name + " is not finite after the optimiser's step";
        break;
      }
  }
  if (what.empty()) return;
  const int64_t update = algo->updates() + (after_step ? 0 : 1);
  const std::string diagnostic = run_dir + "/nonfinite.json";
  if (lead()) {
    nlohmann::json j = {{"update", update},
                        {"env_steps", env_steps},
                        {"what", what},
                        {"last_checkpoint_env_steps", last_checkpoint},
                        {"batch",
                         {{"observations", tensor_summary(batch.observations)},
                          {"actions", tensor_summary(batch.actions)},
                          {"rewards", tensor_summary(batch.rewards)},
                          {"next_observations", tensor_summary(batch.next_observations)},
                          {"terminated", tensor_summary(batch.terminated)}}}};
    nlohmann::json st = nlohmann::json::object();
    for (const auto& [key, value] : stats)
      st[key] =
          std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(std::to_string(value));
    j["statistics"] = st;
    core::write_file_atomic(diagnostic, j.dump(2) + "\n");
  }
  throw core::Error(
      diagnostic, "train",
      "update " + std::to_string(update) + " (env step " + std::to_string(env_steps) +
          "): " + what + "; training stopped, the last checkpoint " +
          (last_checkpoint >= 0 ? "(env step " + std::to_string(last_checkpoint) + ") is kept"
                                : "(none yet)") +
          ", the batch's statistics are in this file");
}

void Trainer::State::reduce_gradients() {
  torch::NoGradGuard no_grad;
  // Each rank's loss is a mean over its share: weighted by the share, the sum over ranks is
  // the mean over the global batch (exact for unequal shares too).
  const double weight = static_cast<double>(local_batch) / global_batch;
  const auto t0 = std::chrono::steady_clock::now();
  struct Timer {  // the all-reduce's time, for the sitting's report
    State& s;
    std::chrono::steady_clock::time_point t0;
    ~Timer() {
      s.reduce_seconds +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      ++s.reduces;
    }
  } timer{*this, t0};
  torch::Tensor g = algo->gradient_buffer();
  if (g.defined()) {
    g.mul_(weight);
    group->all_reduce_sum(g);
    return;
  }
  // An algorithm without a gradient buffer: one bucket packed and unpacked here.
  const std::vector<torch::Tensor> params = algo->parameters();
  std::vector<torch::Tensor> parts;
  for (const auto& p : params)
    parts.push_back(p.grad().defined() ? p.grad().reshape({-1}) : torch::zeros({p.numel()}));
  const torch::Tensor bucket = torch::cat(parts).mul_(weight);
  group->all_reduce_sum(bucket);
  int64_t offset = 0;
  for (const auto& p : params) {
    if (p.grad().defined()) p.grad().copy_(bucket.narrow(0, offset, p.numel()).view_as(p));
    offset += p.numel();
  }
}

nlohmann::json Trainer::State::evaluate_now() {
  std::map<std::string, SplitResult> results;
  if (!group) {
    results = algos::evaluate(*actor, policy_bounds(suite->spec(), config), *suite, *demos, eval,
                              threads);
  } else {
    // This rank's episodes, then every rank's sums: every rank holds the whole evaluation.
    auto sums = algos::evaluate_sums(*actor, policy_bounds(suite->spec(), config), *suite, *demos,
                                     eval, threads, "", {rank, ranks});
    group->wait_for_peers("finish their evaluation episodes");
    std::vector<double> packed;
    for (const auto& [split, r] : sums)
      packed.insert(packed.end(),
                    {r.success, r.ret, r.length, static_cast<double>(r.episodes),
                     static_cast<double>(r.skipped_starts), static_cast<double>(r.failed),
                     static_cast<double>(r.time_limit), static_cast<double>(r.attention_steps),
                     static_cast<double>(r.attention_at_observation),
                     static_cast<double>(r.attention_at_features)});
    const torch::Tensor t = torch::tensor(packed, torch::kFloat64);
    group->all_reduce_sum(t);
    int64_t k = 0;
    for (auto& [split, r] : sums) {
      r.success = t[k++].item<double>();
      r.ret = t[k++].item<double>();
      r.length = t[k++].item<double>();
      r.episodes = static_cast<int>(t[k++].item<double>());
      r.skipped_starts = static_cast<int>(t[k++].item<double>());
      r.failed = static_cast<int>(t[k++].item<double>());
      r.time_limit = static_cast<int>(t[k++].item<double>());
      r.attention_steps = static_cast<int64_t>(t[k++].item<double>());
      r.attention_at_observation = static_cast<int64_t>(t[k++].item<double>());
      r.attention_at_features = static_cast<int64_t>(t[k++].item<double>());
    }
    results = means_of(sums);
  }
  return to_json(results, env_steps);
}

nlohmann::json Trainer::State::evaluate_and_record() {
  const nlohmann::json j = evaluate_now();
  if (!lead()) return j;
  fs::create_directories(run_dir + "/eval");
  core::write_file_atomic(eval_file(run_dir, env_steps), j.dump(2) + "\n");
  return j;
}

void Trainer::State::log_row(const nlohmann::json& eval_json, const TrainStatus& t) {
  const Collector::RewardTally tally = collector->take_reward_tally();
  if (!lead()) {
    stat_sum.clear();
    stat_count = 0;
    return;
  }
  const double seconds = t.sitting_seconds;
  std::map<std::string, double> row{
      {"env_steps", static_cast<double>(env_steps)},
      {"updates", static_cast<double>(algo->updates())},
      {"episodes", static_cast<double>(collector->finished())},
      // No finished training episode (BC has none): no rate, not 0.
      {"train_success", collector->finished() ? train_success() : NAN},
      {"env_steps_per_s", seconds > 0 ? t.sitting_env_steps / seconds : 0.0},
      {"updates_per_s", seconds > 0 ? t.sitting_updates / seconds : 0.0},
      {"elapsed_s", elapsed()}};
  for (const auto& key : algo->stat_names())
    row[key] = stat_count ? stat_sum[key] / stat_count : NAN;
  // R_Itor's terms over this rank's steps since the last row (NaN without R_Itor's distance).
  const double steps = static_cast<double>(tally.steps);
  row["itor_state"] = tally.steps ? tally.state / steps : NAN;
  row["itor_action"] = tally.steps ? tally.action / steps : NAN;
  row["itor_clipped"] = tally.steps ? static_cast<double>(tally.clipped) / steps : NAN;
  for (const char* split : {"seen", "new_demo", "new_map"})
    row[std::string("success_") + split] =
        eval_json.contains(split) ? eval_json[split]["success"].get<double>() : NAN;
  core::MetricsWriter(run_dir + "/metrics.csv", core::MetricsWriter::Format::kCsv).write(row);
  if (events) {  // the same row, one event, and the evaluation's mean returns
    std::vector<std::pair<std::string, double>> values;
    for (const auto& [key, value] : row)
      if (key != "env_steps") values.emplace_back(tensorboard_tag(key, algorithm), value);
    for (const char* split : {"seen", "new_demo", "new_map"})
      if (eval_json.contains(split))
        values.emplace_back(std::string("eval_return/") + split,
                            eval_json[split]["return"].get<double>());
    events->scalars(env_steps, values);
  }
  stat_sum.clear();
  stat_count = 0;
}

namespace {

// Removes `folder` so that a crash part-way leaves nothing that looks whole: renamed aside first
// (to <folder>.del, which open_streams clears).
void remove_folder(const std::string& folder) {
  if (!fs::exists(folder)) return;
  const std::string aside = folder + ".del";
  fs::remove_all(aside);
  fs::rename(folder, aside);
  fs::remove_all(aside);
}

}  // namespace

void Trainer::State::keep_best(const nlohmann::json& evaluation) {
  const std::string& split = train.keep_best;
  if (!lead() || split.empty() || !evaluation.contains(split)) return;
  const double success = evaluation[split]["success"].get<double>();
  const double ret = evaluation[split]["return"].get<double>();
  if (success < best_success || (success == best_success && ret <= best_return)) return;
  best_success = success;
  best_return = ret;
  nlohmann::json chosen = evaluation[split];
  chosen["split"] = split;
  const std::string best = run_dir + "/best";
  fs::remove_all(best + ".new");
  fs::remove_all(best + ".old");
  write_policy(*actor, config, spec, env_steps, fs::absolute(run_dir).lexically_normal().string(),
               best + ".new", {{"best", chosen}});
  if (fs::exists(best)) fs::rename(best, best + ".old");
  fs::rename(best + ".new", best);
  fs::remove_all(best + ".old");
  std::printf("best: %s success %.3f (return %.2f) at %lld env steps: %s\n", split.c_str(), success,
              ret, static_cast<long long>(env_steps), best.c_str());
  std::fflush(stdout);
}

void Trainer::State::open_streams() {
  if (streams_open || !lead()) return;
  streams_open = true;
  const std::string metrics = run_dir + "/metrics.csv";
  if (!resumed && fs::exists(metrics)) fs::remove(metrics);
  // best/: what a crash while replacing it left (see keep_best), then kept or started afresh.
  const std::string best = run_dir + "/best";
  if (!fs::exists(best) && fs::exists(best + ".old")) fs::rename(best + ".old", best);
  fs::remove_all(best + ".new");
  fs::remove_all(best + ".old");
  fs::remove_all(best + ".del");
  if (!resumed) remove_folder(best);
  if (!train.keep_best.empty() && fs::exists(best + "/policy.json")) {
    const std::string file = best + "/policy.json";
    std::string split;
    int64_t at = 0;
    double success = 0, ret = 0;
    try {
      const nlohmann::json section = core::read_json_file(file).at("policy");
      at = section.at("env_steps").get<int64_t>();
      const nlohmann::json& kept = section.at("best");
      split = kept.at("split").get<std::string>();
      success = kept.at("success").get<double>();
      ret = kept.at("return").get<double>();
    } catch (const nlohmann::json::exception& e) {
      throw core::Error(file, "policy.best",
                        std::string("unreadable (") + e.what() +
                            "): remove the folder to start the best policy afresh");
    } catch (const core::Error& e) {  // not JSON
      throw core::Error(
          file, "policy.best",
          "unreadable (" + e.message() + "): remove the folder to start the best policy afresh");
    }
    if (split != train.keep_best) {
      std::printf("best: %s was chosen by %s, this run chooses by %s: started afresh\n",
                  best.c_str(), split.c_str(), train.keep_best.c_str());
      remove_folder(best);
    } else if (at > env_steps) {
      // Taken after the checkpoint this run resumed from: its evaluation row is gone too.
      std::printf("best: %s is from %lld env steps, after the checkpoint (%lld): started afresh\n",
                  best.c_str(), static_cast<long long>(at), static_cast<long long>(env_steps));
      remove_folder(best);
    } else {
      best_success = success;
      best_return = ret;
    }
  }
  if (!train.tensorboard) return;
  events = std::make_unique<core::EventWriter>(run_dir + "/tb", resumed ? env_steps : -1);
  if (!events->damage().empty())
    std::fprintf(stderr, "itorl: note: %s: %s; the stream goes on from the record before it\n",
                 events->path().c_str(), events->damage().c_str());
  else if (events->dropped() > 0)
    std::printf("tensorboard: %s: %d record(s) written after the checkpoint dropped\n",
                events->path().c_str(), events->dropped());
  if (!events->continued()) {
    // Markdown: indented four spaces, the config shows as code.
    std::string text;
    size_t at = 0;
    while (at < config_text.size()) {
      const size_t nl = config_text.find('\n', at);
      const size_t end = nl == std::string::npos ? config_text.size() : nl;
      text += "    " + config_text.substr(at, end - at) + "\n";
      at = end + 1;
    }
    events->text("config", env_steps, text);
  }
}

}  // namespace itorl::algos
