// itorl_track_floor: what following a demonstration without learning achieves, on every split of
// a suite's demos, evaluated as `itorl eval` does (the same demos, the same episode seeds, the
// world perturbed as at execution). Two followers, both blind to ω:
//   replay   plays the demo's actions in order, open loop (its last action once it runs out);
//   nearest  plays the action of the demo state nearest to the current one in the env's feature
//            space (R_Itor's nearest neighbour), closed loop.
// A learned imitator is worth its training where it beats both: the floor beside every number.
//
//   build/benchmarks/itorl_track_floor --suite manip/grasp --preset small
//   build/benchmarks/itorl_track_floor --demos runs/X/demos.h5 --follower nearest
// No torch: envs and core only.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <string>

#include <cxxopts.hpp>

#include "core/demo.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "envs/registry.h"

namespace {
using namespace itorl;

int run(int argc, char** argv) {
  cxxopts::Options cli("itorl_track_floor", "Success of following each demo without learning");
  cli.add_options()("suite", "suite to generate demos of", cxxopts::value<std::string>())(
      "preset", "its preset", cxxopts::value<std::string>()->default_value("small"))(
      "seed", "demo seed (a run's config seed)", cxxopts::value<uint64_t>()->default_value("1"))(
      "demos", "a demo file instead of --suite", cxxopts::value<std::string>())(
      "follower", "replay, nearest or both", cxxopts::value<std::string>()->default_value("both"))(
      "eval-seed", "episode i draws its perturbation from this + i (eval.seed)",
      cxxopts::value<uint64_t>()->default_value("12345"))("h,help", "this help");
  const auto args = cli.parse(argc, argv);
  if (args.count("help")) {
    std::printf("%s\n", cli.help().c_str());
    return 0;
  }
  if (args.count("suite") == args.count("demos"))
    throw core::Error("", "--suite/--demos", "give exactly one of them");
  const std::string follower = args["follower"].as<std::string>();
  if (follower != "replay" && follower != "nearest" && follower != "both")
    throw core::Error("", "--follower", "'" + follower + "': expected replay, nearest or both");

  std::unique_ptr<envs::TaskSuite> suite;
  core::DemoSet set;
  if (args.count("demos")) {
    const std::string path = args["demos"].as<std::string>();
    set = core::read_demo_file(path);
    suite = envs::make_suite(set.spec, path);
  } else {
    suite =
        envs::make_preset_suite(args["suite"].as<std::string>(), args["preset"].as<std::string>());
    set = suite->generate(args["seed"].as<uint64_t>(), nullptr);
  }
  const uint64_t eval_seed = args["eval-seed"].as<uint64_t>();
  auto env = suite->make_env();
  std::printf("%-8s %-9s %8s %9s %8s %7s\n", "follower", "split", "episodes", "success", "± s.e.",
              "length");
  for (const std::string f : {"replay", "nearest"}) {
    if (follower != "both" && follower != f) continue;
    for (const auto& split : core::split_names()) {
      const std::vector<int> indices = set.indices(split);
      if (indices.empty()) continue;
      int successes = 0;
      double length = 0;
      for (size_t j = 0; j < indices.size(); ++j) {
        const core::Demo& demo = set.demos[static_cast<size_t>(indices[j])];
        envs::Task task;
        task.info = demo.task;
        task.demo = &demo;
        env->reset(task, eval_seed + j);
        for (int step = 0;; ++step) {
          const int t = f == "replay" ? std::min(step, demo.length() - 1)
                                      : core::nearest_step(demo, env->features().data());
          const envs::StepResult r = env->step(demo.actions.row(t).transpose());
          if (r.terminated || r.truncated) {
            successes += r.info.success ? 1 : 0;
            length += step + 1;
            break;
          }
        }
      }
      const double n = static_cast<double>(indices.size()), p = successes / n;
      std::printf("%-8s %-9s %8d %9.3f %8.3f %7.1f\n", f.c_str(),
                  split == core::kSplitTrain ? "seen" : split.c_str(), static_cast<int>(n), p,
                  std::sqrt(p * (1 - p) / n), length / n);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "itorl_track_floor: error: %s\n", e.what());
    return 1;
  }
}
