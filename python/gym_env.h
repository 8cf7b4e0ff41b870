#pragma once
// python::GymEnv and python::GymVecEnv: a suite's env with Gymnasium's episode contract, the C++
// half of itorl.make and itorl.make_vec. An episode is a task of the suite's demo set: reset
// draws a demo (or takes the one asked for) and starts the env on its task, as the evaluation
// does; the policy reads that demo (GymEnv::demo()). No Python and no torch here: the module
// (python/module.cpp) converts, and tests/benchmarks may drive these directly.
//
// Seeds follow Gymnasium: reset(seed) starts the env's random stream again from `seed` (the
// demo drawn, the episode's own seed: obstacles); reset() without one continues it. The vector
// env's env i is seeded seed + i (gymnasium.vector's rule), and so steps exactly as a GymEnv made
// with seed + i does, whatever the thread count.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/demo.h"
#include "core/rng.h"
#include "core/thread_pool.h"
#include "envs/env.h"
#include "envs/task_suite.h"

namespace itorl::python {

/// The largest start_noise reset() takes: train.start_noise's range.
inline constexpr double kMaxStartNoise = 100;

/// What reset() may be told (Gymnasium's `options`).
struct ResetOptions {
  std::string split = core::kSplitTrain;  ///< "train" ("seen"), "new_demo" or "new_map"
  int demo = -1;                          ///< the demo's place in its split; -1: drawn uniformly
  int start_step = 0;                     ///< start near this step of the demo (Env::start_state)
  double start_noise = 0;                 ///< with this noise (0 and step 0: the demo's own start)
};

class GymEnv {
 public:
  GymEnv(std::shared_ptr<const envs::TaskSuite> suite, std::shared_ptr<const core::DemoSet> demos,
         uint64_t seed);

  const envs::EnvSpec& spec() const { return suite_->spec(); }
  const envs::TaskSuite& suite() const { return *suite_; }
  const core::DemoSet& demos() const { return *demos_; }

  /// Throws the Error reset() would for `options` that do not fit (a split without demos, a demo
  /// place outside it, a start step past the demo's end or past every demo's, start_noise outside
  /// [0, kMaxStartNoise]); changes nothing.
  void check(const ResetOptions& options) const;
  /// Starts an episode; returns its first observation. An Error names the option that does not
  /// fit (check()), or says the start drawn was not finite; the env's random stream is reseeded
  /// only for options that fit. A drawn demo is one long enough for options.start_step.
  Eigen::VectorXf reset(std::optional<uint64_t> seed, const ResetOptions& options);
  /// Ends the episode without a step: started() is false until the next reset().
  void forget() { demo_ = -1; }
  /// One step; an Error before reset() or after the episode ended (Env's contract).
  envs::StepResult step(const Eigen::Ref<const Eigen::VectorXf>& action);

  bool started() const { return demo_ >= 0; }
  /// The demo of the current episode (its index in demos()) and its split's report name.
  const core::Demo& demo() const;
  int demo_index() const { return demo_; }
  const envs::Env& env() const { return *env_; }
  /// The features of every state of this episode so far (steps + 1 rows): its path.
  core::MatrixRF path() const;
  /// The current state's features (F values): the path's last row.
  const float* features() const { return path_.data() + path_.size() - spec().feature_dim; }
  /// The outcome of the last step in the env's words: "success", its failure word,
  /// "time_limit", "ended" (inside the MDP otherwise) or "" (running).
  const std::string& outcome() const { return outcome_; }
  /// The current state drawn as the suite draws an episode (the demo, the path so far), as
  /// `width` × height × 3 bytes (height from the suite's picture aspect).
  std::vector<uint8_t> render(int width, int* height) const;

 private:
  std::shared_ptr<const envs::TaskSuite> suite_;
  std::shared_ptr<const core::DemoSet> demos_;
  std::unique_ptr<envs::Env> env_;
  core::Rng rng_;
  int demo_ = -1;
  struct Split {
    std::vector<int> indices;  // its demos' indices in the set
    int longest = 0;           // the longest of its demos' lengths
  };
  std::map<std::string, Split> splits_;             // the splits with demos, made once
  std::vector<float> path_;                         // (steps + 1) × F features, row by row
  std::string outcome_;
};

/// N GymEnvs stepped together on `threads` threads, auto-resetting as Gymnasium's vector envs
/// do by default (next step): the step after an env's episode ended resets it instead, ignoring
/// its action, and returns the new first observation with reward 0 and both flags false.
/// Inputs are checked for every env before any env moves (the options of reset, every action of
/// step); an Error from an env itself after that leaves every env unstarted, to reset() again.
class GymVecEnv {
 public:
  GymVecEnv(std::shared_ptr<const envs::TaskSuite> suite,
            std::shared_ptr<const core::DemoSet> demos, int num_envs, uint64_t seed, int threads);

  int size() const { return static_cast<int>(envs_.size()); }
  GymEnv& env(int i) { return envs_[static_cast<size_t>(i)]; }
  const envs::EnvSpec& spec() const { return envs_.front().spec(); }

  /// Resets every env (env i with seed + i when `seed` is given) into `observations` (N, S);
  /// env i on the demo at `places[i]` of the split when `places` (N values) is not empty, else
  /// on a drawn one. Auto-resets draw theirs.
  void reset(std::optional<uint64_t> seed, const ResetOptions& options,
             const std::vector<int>& places, float* observations);
  /// Steps (or auto-resets) every env with row i of `actions` (N, A, row-major), writing row i
  /// of each output. `reset` (N): 1 where this call reset env i.
  void step(const float* actions, float* observations, double* rewards, uint8_t* terminated,
            uint8_t* truncated, uint8_t* reset);

 private:
  // Throws the first env's error, if any, leaving every env unstarted.
  void fail_on(const std::vector<std::string>& errors, const char* what);

  std::vector<GymEnv> envs_;
  std::vector<uint8_t> ended_;
  bool started_ = false;     // reset() succeeded, and no step failed since
  ResetOptions auto_reset_;  // the options of the last reset(), for the auto-resets
  core::ThreadPool pool_;
};

}  // namespace itorl::python
