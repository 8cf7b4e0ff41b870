// itorl_profile: where one SAC update's time goes, by torch operator (torch's autograd
// profiler, CPU). Runs the update of BM_SacUpdateReduced (or BM_SacUpdate's shapes with
// --reference) a few times unprofiled, then K times profiled, and prints per operator: calls
// per update, total time per update (inclusive of the operators it calls) and the share of the
// update's wall time, the largest first; then the operator count and wall time per update, split
// into computing the gradients and applying them (optimisers, target update); then the update's
// floating-point work by layer kind (models::FlopCounter), the rate it ran at, and that as a
// share of this machine's 1024² sgemm rate measured in the same run on 1 and 2 threads.
//
//   build/benchmarks/itorl_profile [--reference] [--autograd] [--updates K] [--dropout P] [--top N]
//                                  [--callers OP]   (who calls OP, e.g. aten::select)
//
// --autograd: torch's operator-by-operator layers (actor.fused, critic.fused false) instead of
// the default fused layers (models/fused_layers.h).

#include <torch/csrc/autograd/profiler_legacy.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>

#include "models/flop_counter.h"
#include "sac_fixture.h"

using namespace itorl;
using namespace itorl::bench;
namespace profiler = torch::autograd::profiler;

int main(int argc, char** argv) {
  bool reference = false, fused = true;
  int updates = 20, top = 30;
  double dropout = -1;
  std::string callers_of;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--reference")
      reference = true;
    else if (a == "--autograd")
      fused = false;
    else if (a == "--updates" && i + 1 < argc)
      updates = std::max(1, std::atoi(argv[++i]));
    else if (a == "--top" && i + 1 < argc)
      top = std::max(1, std::atoi(argv[++i]));
    else if (a == "--dropout" && i + 1 < argc)
      dropout = std::atof(argv[++i]);
    else if (a == "--callers" && i + 1 < argc)
      callers_of = argv[++i];
    else {
      std::fprintf(
          stderr,
          "usage: itorl_profile [--reference] [--autograd] [--updates K] [--dropout P] [--top N] "
          "[--callers OP]\n");
      return 2;
    }
  }
  set_threads();
  torch::manual_seed(0);
  auto actor = reference ? models::DaActorOptions{} : reduced_actor();
  auto critic = reference ? models::DaCriticOptions{} : reduced_critic();
  if (dropout >= 0) actor.dropout = critic.dropout = dropout;
  actor.fused = critic.fused = fused;
  const auto demos = random_demos(reference ? 6 : 5);
  const auto batch = random_batch(demos, reference ? 298 : 51);
  auto sac = make_sac(actor, critic);
  for (int i = 0; i < 3; ++i) sac->update(batch);  // warm-up

  // The two halves of an update, unprofiled: the losses and their gradients, then the
  // optimiser steps and the targets' soft update.
  double compute_ms = 0, apply_ms = 0;
  for (int i = 0; i < updates; ++i) {
    const auto a = std::chrono::steady_clock::now();
    sac->compute_gradients(batch);
    const auto b = std::chrono::steady_clock::now();
    sac->apply_gradients();
    const auto c = std::chrono::steady_clock::now();
    compute_ms += std::chrono::duration<double, std::milli>(b - a).count();
    apply_ms += std::chrono::duration<double, std::milli>(c - b).count();
  }
  models::FlopCount work;
  {
    models::FlopCounter counter;
    sac->update(batch);
    work = counter.count();
  }
  compute_ms /= updates;
  apply_ms /= updates;
  const double plain_ms = compute_ms + apply_ms;

  profiler::enableProfilerLegacy(
      torch::profiler::impl::ProfilerConfig(torch::profiler::impl::ProfilerState::CPU));
  for (int i = 0; i < updates; ++i) sac->update(batch);
  const profiler::thread_event_lists lists = profiler::disableProfilerLegacy();

  struct Stat {
    int64_t calls = 0;
    double us = 0;
  };
  std::map<std::string, Stat> stats;
  std::map<std::string, int64_t> callers;  // the operator enclosing each call of callers_of
  int64_t ops = 0;
  for (const auto& list : lists) {
    std::vector<const profiler::LegacyEvent*> open;  // push events awaiting their pop
    for (const auto& e : list) {
      if (e.kind() == profiler::EventKind::PushRange) {
        open.push_back(&e);
      } else if (e.kind() == profiler::EventKind::PopRange && !open.empty()) {
        const profiler::LegacyEvent* start = open.back();
        open.pop_back();
        if (!callers_of.empty() && callers_of == start->name())
          ++callers[open.empty() ? "(top level)" : open.back()->name()];
        Stat& s = stats[start->name()];
        ++s.calls;
        s.us += start->cpuElapsedUs(e);
        ++ops;
      }
    }
  }
  std::vector<std::pair<std::string, Stat>> sorted(stats.begin(), stats.end());
  std::sort(sorted.begin(), sorted.end(),
            [](const auto& a, const auto& b) { return a.second.us > b.second.us; });
  std::printf("%s%s update (%s), %d updates, torch threads %d, dropout %.2f\n",
              reference ? "BM_SacUpdate" : "BM_SacUpdateReduced", fused ? "" : "Autograd",
              reference ? "6 demos x 298 rows, paper sizes" : "5 demos x 51 rows, reduced sizes",
              updates, torch::get_num_threads(), actor.dropout);
  std::printf("%-44s %10s %12s %8s\n", "operator", "calls/upd", "ms/upd", "share");
  for (int i = 0; i < std::min<int>(top, static_cast<int>(sorted.size())); ++i) {
    const auto& [name, s] = sorted[static_cast<size_t>(i)];
    std::printf("%-44s %10.1f %12.3f %7.1f%%\n", name.substr(0, 44).c_str(),
                static_cast<double>(s.calls) / updates, s.us / 1000 / updates,
                100 * s.us / 1000 / updates / plain_ms);
  }
  if (!callers_of.empty()) {
    std::printf("\ncallers of %s (calls per update):\n", callers_of.c_str());
    for (const auto& [name, n] : callers)
      std::printf("  %-60s %10.1f\n", name.c_str(), static_cast<double>(n) / updates);
  }
  std::printf("operators per update (every recorded call, nested included): %.0f\n",
              static_cast<double>(ops) / updates);
  std::printf(
      "wall time per update: %.2f ms unprofiled (gradients %.2f ms, applying them %.2f ms)\n",
      plain_ms, compute_ms, apply_ms);
  const int threads = torch::get_num_threads();
  double peak[2];
  for (int t = 1; t <= 2; ++t) {
    torch::set_num_threads(t);
    peak[t - 1] = models::sgemm_peak_gflops();
  }
  torch::set_num_threads(threads);
  const double rate = work.total() / (plain_ms / 1000) / 1e9;
  std::printf("work per update: %s, %.0f operator calls counted\n", work.describe().c_str(),
              static_cast<double>(work.operators));
  for (int k = 0; k < models::kFlopKinds; ++k)
    std::printf("  %-11s %5.1f %% of the work\n",
                models::flop_kind_name(static_cast<models::FlopKind>(k)),
                100 * work.flops[static_cast<size_t>(k)] / work.total());
  std::printf(
      "rate: %.2f GFLOP/s on %d thread(s); sgemm 1024^2 peak %.1f GFLOP/s on 1 thread, %.1f on 2: "
      "%.1f %% of the %d-thread peak\n",
      rate, threads, peak[0], peak[1], 100 * rate / peak[std::min(threads, 2) - 1], threads);
  return 0;
}
