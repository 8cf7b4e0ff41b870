#include "algos/demo_sampler.h"

#include <algorithm>
#include <string>

#include "core/error.h"

namespace itorl::algos {

DemoSampler::DemoSampler(int demos, double failure_weighted, int window)
    : demos_(demos), window_(window), share_(failure_weighted) {
  if (demos < 1) throw core::Error("", "demos", "the demo set has no train split");
  if (!(failure_weighted >= 0 && failure_weighted <= 1))
    throw core::Error("", "train.failure_weighted",
                      "must be in [0, 1] (the share of failure-weighted demo draws), got " +
                          std::to_string(failure_weighted));
  if (window < 1)
    throw core::Error("", "train.failure_window",
                      "must be >= 1 (the episodes per demo a failure rate is taken over)");
  if (weighted()) {
    outcomes_.resize(static_cast<size_t>(demos));
    failures_.assign(static_cast<size_t>(demos), 0);
  }
}

double DemoSampler::failure_rate(int demo) const {
  if (!weighted()) return 1.0;
  const auto& o = outcomes_.at(static_cast<size_t>(demo));
  if (o.empty()) return 1.0;
  return static_cast<double>(failures_[static_cast<size_t>(demo)]) / static_cast<double>(o.size());
}

int DemoSampler::draw(core::Rng& rng) const {
  const auto n = static_cast<uint64_t>(demos_);
  if (!weighted() || rng.uniform() >= share_) return static_cast<int>(rng.below(n));
  // Once per episode, O(demos): fine next to the episode's steps.
  std::vector<double> cumulative(static_cast<size_t>(demos_));
  double total = 0;
  for (int d = 0; d < demos_; ++d) cumulative[static_cast<size_t>(d)] = total += failure_rate(d);
  if (total <= 0) return static_cast<int>(rng.below(n));  // every demo succeeding: uniform
  // The first demo whose cumulative weight exceeds u (a demo of weight 0 never is); u rounded
  // up to the total: the last demo with weight.
  const auto at = std::upper_bound(cumulative.begin(), cumulative.end(), rng.uniform(0.0, total));
  if (at != cumulative.end()) return static_cast<int>(at - cumulative.begin());
  int last = demos_ - 1;
  while (failure_rate(last) <= 0) --last;
  return last;
}

void DemoSampler::record(int demo, bool success) {
  if (!weighted()) return;
  auto& o = outcomes_.at(static_cast<size_t>(demo));
  int& failed = failures_[static_cast<size_t>(demo)];
  o.push_back(success ? 0 : 1);
  failed += success ? 0 : 1;
  if (static_cast<int>(o.size()) > window_) {
    failed -= o.front();
    o.erase(o.begin());
  }
}

const std::vector<uint8_t>& DemoSampler::outcomes(int demo) const {
  static const std::vector<uint8_t> none;
  return weighted() ? outcomes_.at(static_cast<size_t>(demo)) : none;
}

void DemoSampler::set_outcomes(int demo, std::vector<uint8_t> outcomes) {
  if (!weighted()) return;
  if (static_cast<int>(outcomes.size()) > window_)
    throw core::Error("", "outcomes",
                      "demo " + std::to_string(demo) + " has " + std::to_string(outcomes.size()) +
                          " outcomes, more than train.failure_window " + std::to_string(window_));
  int failed = 0;
  for (uint8_t v : outcomes) {
    if (v > 1)
      throw core::Error("", "outcomes",
                        "an outcome is 0 (succeeded) or 1 (failed), got " + std::to_string(v));
    failed += v;
  }
  outcomes_.at(static_cast<size_t>(demo)) = std::move(outcomes);
  failures_[static_cast<size_t>(demo)] = failed;
}

}  // namespace itorl::algos
