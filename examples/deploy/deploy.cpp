// deploy: a trained imitator run by a program outside itorl (itorl::Imitator, no torch API).
// It loads a run (or an exported policy) and a demo file, and for each demo of the file (or of
// one split) hands the imitator the demo, drives an env of the demo's suite through the
// registry from the demo's start, and counts the episodes that reach the goal.
//
// usage: deploy RUN_OR_POLICY DEMOS.h5 [--split seen|new_demo|new_map] [--episodes N]
//                                      [--seed S] [--sample]
// Episode i's world (the maze's obstacles) is drawn from seed S + i (default 12345, itorl
// eval's): on a run's own demos.h5 it reproduces `itorl eval`'s episodes of that split.

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "algos/imitator.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "envs/registry.h"

namespace {

int usage() {
  std::fprintf(stderr,
               "usage: deploy RUN_OR_POLICY DEMOS.h5 [--split seen|new_demo|new_map] "
               "[--episodes N] [--seed S] [--sample]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) return usage();
  std::string split;
  long episodes = -1;
  unsigned long long seed = 12345;
  bool sample = false;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--split" && i + 1 < argc) {
      split = argv[++i];
      if (split == "seen") split = "train";  // the file's name for it
    } else if (a == "--episodes" && i + 1 < argc) {
      episodes = std::strtol(argv[++i], nullptr, 10);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--sample") {
      sample = true;
    } else {
      return usage();
    }
  }
  try {
    itorl::Imitator imitator(argv[1]);
    const std::string file = argv[2];
    const itorl::core::DemoSet demos = itorl::core::read_demo_file(file);
    const auto suite = itorl::envs::make_suite(demos.spec, file);
    auto env = suite->make_env();
    std::printf("%s: %s policy (%lld env steps), %d observations -> %d actions\n", argv[1],
                imitator.suite().c_str(), static_cast<long long>(imitator.env_steps()),
                imitator.observation_dim(), imitator.action_dim());
    long run = 0, successes = 0;
    double steps = 0;
    for (const itorl::core::Demo& demo : demos.demos) {
      if (!split.empty() && demo.task.split != split) continue;
      if (episodes >= 0 && run >= episodes) break;
      imitator.set_demo(demo);  // encoded once; every act() below follows it
      itorl::envs::Task task;
      task.info = demo.task;
      task.demo = &demo;
      Eigen::VectorXf observation = env->reset(task, seed + static_cast<unsigned long long>(run));
      for (;;) {
        const itorl::envs::StepResult r = env->step(imitator.act(observation, sample));
        observation = r.observation;
        if (r.terminated || r.truncated) {
          successes += r.info.success ? 1 : 0;
          break;
        }
      }
      steps += env->steps();
      ++run;
    }
    if (run == 0) throw itorl::core::Error(file, "--split", "no demos in split '" + split + "'");
    std::printf("%ld of %ld episodes reached the goal: success %.3f, mean length %.1f (%s)\n",
                successes, run, static_cast<double>(successes) / static_cast<double>(run),
                steps / static_cast<double>(run), file.c_str());
    return 0;
  } catch (const std::exception& e) {  // itorl's errors name the file and the field
    std::fprintf(stderr, "deploy: error: %s\n", e.what());
    return 1;
  }
}
