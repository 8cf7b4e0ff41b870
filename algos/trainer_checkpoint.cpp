// algos::Trainer's checkpoints: one file, or with ranks a set committed by rank 0's latest.pt;
// resume from them.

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
#include <sstream>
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

namespace {

std::string rank_file(const std::string& run_dir, int rank, int64_t generation) {
  return run_dir + "/checkpoints/rank" + std::to_string(rank) + "-" + std::to_string(generation) +
         ".pt";
}

}  // namespace

void Trainer::checkpoint() {
  State& s = *s_;
  auto write = [&](torch::serialize::OutputArchive& archive) {
    s.algo->save(archive);
    s.replay->save(archive);
    archive.write("trainer/counters", torch::tensor({s.env_steps, s.collector->finished(),
                                                     s.collector->successes(), s.stat_count},
                                                    torch::kLong));
    std::vector<double> sums;
    for (const auto& key : s.algo->stat_names()) sums.push_back(s.stat_sum[key]);
    archive.write("trainer/stat_sum", torch::tensor(sums, torch::kDouble));
    const Collector::RewardTally& tally = s.collector->reward_tally();
    archive.write("trainer/reward_tally",
                  torch::tensor({tally.state, tally.action, static_cast<double>(tally.clipped),
                                 static_cast<double>(tally.steps)},
                                torch::kDouble));
    archive.write("trainer/elapsed", torch::tensor({s.elapsed()}, torch::kDouble));
    // Whether this step's evaluation (its metrics row) came before this checkpoint.
    archive.write("trainer/evaluated_at", torch::tensor({s.evaluated_at}, torch::kLong));
    archive.write("trainer/rng", rng_tensor(s.rng));
    archive.write("trainer/torch_rng", generator_state());
    archive.write("trainer/ranks", torch::tensor({int64_t{s.ranks}, s.generation}, torch::kLong));
    s.collector->save(archive);
  };
  const std::string latest = s.run_dir + "/checkpoints/latest.pt";
  if (s.ranks == 1) {
    save_archive(latest, write);
    s.last_checkpoint = s.env_steps;
    s.checkpoint_current = true;
    return;
  }
  // A set: the other ranks' files of the next generation, then rank 0's latest.pt naming it
  // (the commit: a crash before it leaves the previous set whole), then the old files go.
  ++s.generation;
  if (!s.lead()) save_archive(rank_file(s.run_dir, s.rank, s.generation), write);
  s.group->wait_for_peers("write their checkpoint files");
  if (s.lead()) save_archive(latest, write);
  s.group->wait_for_peers("see the checkpoint set committed (rank 0's latest.pt)");
  s.last_checkpoint = s.env_steps;
  s.checkpoint_current = true;
  if (!s.lead()) {
    const std::string prefix = "rank" + std::to_string(s.rank) + "-";
    const std::string keep = fs::path(rank_file(s.run_dir, s.rank, s.generation)).filename();
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(s.run_dir + "/checkpoints", ec)) {
      const std::string name = e.path().filename();
      if (name.rfind(prefix, 0) == 0 && name != keep && e.path().extension() == ".pt")
        fs::remove(e.path(), ec);
    }
  }
}

void Trainer::resume() {
  State& s = *s_;
  const std::string latest = s.run_dir + "/checkpoints/latest.pt";
  // Rank 0's latest.pt names the set: its ranks and generation, sent to every rank.
  int64_t written_by = 1, generation = 0;
  if (s.lead()) {
    load_archive(latest, [&](torch::serialize::InputArchive& archive) {
      torch::Tensor t;
      if (archive.try_read("trainer/ranks", t)) {
        written_by = t[0].item<int64_t>();
        generation = t[1].item<int64_t>();
      }
    });
  }
  if (s.group) {
    const torch::Tensor set = torch::tensor(
        {static_cast<double>(written_by), static_cast<double>(generation)}, torch::kFloat64);
    s.group->broadcast(set);
    written_by = static_cast<int64_t>(set[0].item<double>());
    generation = static_cast<int64_t>(set[1].item<double>());
  }
  if (written_by != s.ranks)
    throw core::Error(latest, "ranks",
                      "this checkpoint was written by " + std::to_string(written_by) +
                          " rank(s); resume it with --ranks " + std::to_string(written_by) +
                          " (this run has " + std::to_string(s.ranks) + ")");
  s.generation = generation;
  const std::string path = s.lead() ? latest : rank_file(s.run_dir, s.rank, generation);
  load_archive(path, [&](torch::serialize::InputArchive& archive) {
    s.algo->load(archive);
    s.replay->load(archive);
    torch::Tensor counters, sums, elapsed, rng, torch_rng;
    archive.read("trainer/counters", counters);
    s.env_steps = counters[0].item<int64_t>();
    // Checkpoints before it was written: unknown (-2), this step's row is kept as it was.
    torch::Tensor evaluated;
    s.evaluated_at =
        archive.try_read("trainer/evaluated_at", evaluated) ? evaluated[0].item<int64_t>() : -2;
    s.last_checkpoint = s.env_steps;
    s.collector->set_counts(counters[1].item<int64_t>(), counters[2].item<int64_t>());
    s.stat_count = counters[3].item<int64_t>();
    archive.read("trainer/stat_sum", sums);
    const std::vector<std::string> names = s.algo->stat_names();
    if (sums.numel() != static_cast<int64_t>(names.size()))
      throw core::Error("", "trainer/stat_sum", "written by another method");
    int64_t k = 0;
    for (const auto& key : names) s.stat_sum[key] = sums[k++].item<double>();
    torch::Tensor tally;  // absent in checkpoints from before the metric: a fresh tally
    if (archive.try_read("trainer/reward_tally", tally)) {
      if (tally.numel() != 4) throw core::Error("", "trainer/reward_tally", "expected 4 values");
      s.collector->set_reward_tally({tally[0].item<double>(), tally[1].item<double>(),
                                     static_cast<int64_t>(tally[2].item<double>()),
                                     static_cast<int64_t>(tally[3].item<double>())});
    }
    archive.read("trainer/elapsed", elapsed);
    s.elapsed_before = elapsed[0].item<double>();
    archive.read("trainer/rng", rng);
    archive.read("trainer/torch_rng", torch_rng);
    s.collector->load(archive);
    s.rng = rng_from(rng);
    set_generator_state(torch_rng);
  });
  if (s.group) {
    s.group->wait_for_peers("load their checkpoint files");
    s.group->broadcast(s.algo->state_buffers());  // one set of networks, rank 0's
  }
  s.policy->invalidate();
  s.resumed = true;
  s.checkpoint_current = true;
  // Rows logged after the checkpoint (a crash, not a clean stop) would repeat: drop them, and
  // any row cut short. The env_steps column decides (columns are in name order). A row at the
  // checkpoint's own step was logged after it (the at-end evaluation of a run whose last
  // iteration checkpointed without evaluating) unless the checkpoint says it was evaluated.
  const std::string metrics = s.run_dir + "/metrics.csv";
  if (s.lead() && fs::exists(metrics)) {
    const std::string before = core::read_file(metrics);
    std::istringstream in(before);
    std::string header, line, kept;
    std::getline(in, header);
    const std::vector<std::string> names = core::split_csv(header);
    const auto found = std::find(names.begin(), names.end(), "env_steps");
    if (found == names.end())
      throw core::Error(metrics, "env_steps", "no such column in the header");
    const auto column = static_cast<size_t>(found - names.begin());
    kept = header + "\n";
    const auto last = static_cast<double>(s.env_steps);
    const bool row_here_is_after = s.evaluated_at != -2 && s.evaluated_at != s.env_steps;
    while (std::getline(in, line)) {
      const std::vector<std::string> cells = core::split_csv(line);
      if (cells.size() != names.size()) continue;  // cut short
      char* end = nullptr;
      const double steps = std::strtod(cells[column].c_str(), &end);
      if (end != cells[column].c_str() && (steps < last || (steps == last && !row_here_is_after)))
        kept += line + "\n";
    }
    if (kept != before) core::write_file_atomic(metrics, kept);  // nothing to drop: untouched
  }
}

}  // namespace itorl::algos
