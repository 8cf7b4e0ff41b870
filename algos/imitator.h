#pragma once
// itorl::Imitator: a trained imitator for programs outside itorl (a robot's controller, a
// simulator of one's own). Load a run folder or an exported policy, hand it one demonstration of
// the task at hand, ask for an action per observation: paper Fig. 1's deployment, no fine-tuning.
//
//   itorl::Imitator imitator("runs/daac");        // or a folder written by `itorl export`
//   imitator.set_demo(demo);                        // encodes the demo once
//   Eigen::VectorXf a = imitator.act(observation);  // deterministic; act(o, true) samples
//
// No torch in this header: a program links itorl::itorl_algos (find_package(itorl)) and needs
// nothing of libtorch's API. examples/deploy/ is a whole program.
//
// Threads: an Imitator is not thread-safe (act() reuses its cached demo encoding); one
// Imitator per thread is. ImitatorOptions::threads sets torch's intra-op threads, which are
// process-wide: the last Imitator made decides for all.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/demo.h"

namespace itorl {

struct ImitatorOptions {
  int threads = 1;  ///< torch's intra-op threads (process-wide), >= 1
};

class Imitator {
 public:
  /// Loads `folder`: a run (config.json, demos.h5, checkpoints/latest.pt) or a policy folder
  /// (policy.json, policy.pt): the architecture from its config, the weights and the
  /// observation normaliser from the checkpoint, after the plug-in libraries the config
  /// records. An Error names the file and the field that is missing or does not fit.
  explicit Imitator(const std::string& folder, ImitatorOptions options = {});
  ~Imitator();
  Imitator(Imitator&&) noexcept;
  Imitator& operator=(Imitator&&) noexcept;
  Imitator(const Imitator&) = delete;
  Imitator& operator=(const Imitator&) = delete;

  int observation_dim() const;  ///< S: what act() takes
  int action_dim() const;       ///< A: what it returns
  /// The suite the policy was trained on ("maze/multi/noobs/coord").
  const std::string& suite() const;
  /// The env steps of the checkpoint the weights come from; -1 if not recorded.
  int64_t env_steps() const;
  /// Per-dimension action bounds; act() returns actions inside them.
  const std::vector<double>& action_low() const;
  const std::vector<double>& action_high() const;

  /// The demonstration to follow from now on: encoded once here (its states and actions), so
  /// each act() costs only the query. The Imitator keeps a copy. An Error if its observation
  /// or action width is not the policy's, or it has no step.
  void set_demo(const core::Demo& demo);
  /// The action for `observation` (S values) under the current demo: the policy's
  /// deterministic action (tanh of its mean, scaled into the bounds), or a sample of it when
  /// `sample`. An Error before set_demo(), or for another width or a non-finite value.
  Eigen::VectorXf act(const Eigen::Ref<const Eigen::VectorXf>& observation, bool sample = false);

  /// N demonstrations at once, one per row of act_batch() (N envs, each on its own task): each
  /// encoded once, as set_demo() does (the same demo twice is encoded once). The same Errors.
  void set_demos(const std::vector<core::Demo>& demos);
  /// The actions (N, A) for observations (N, S), row i under demo i of set_demos(), or under
  /// set_demo()'s one demo for every row. One forward pass for the N rows. An Error before a
  /// demo is set, for another row count or width, or a non-finite value.
  core::MatrixRF act_batch(const core::MatrixRF& observations, bool sample = false);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace itorl
