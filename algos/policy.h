#pragma once
// algos::DemoPolicy: acting with an actor in envs, each env under its own demo. The demos'
// encoding is computed once and reused for every step until the demos or the weights change,
// so a step costs only the query path.

#include <torch/torch.h>

#include <vector>

#include "core/demo.h"
#include "envs/env.h"
#include "models/networks.h"

namespace itorl::algos {

/// The env's action bounds, as the networks take them; `scale` > 1 widens the box about its
/// centre by that factor (`actor.action_scale`, the public reference's 1.2 on the maze: the
/// policy reaches the env's bounds without saturating its tanh, and the env clips).
models::ActionBounds action_bounds(const envs::EnvSpec& spec, double scale = 1.0);

class DemoPolicy {
 public:
  /// Acts with `actor` (not owned; must outlive this), its actions mapped into `bounds`.
  explicit DemoPolicy(models::Actor& actor, models::ActionBounds bounds = {})
      : actor_(actor), bounds_(std::move(bounds)) {}
  /// Sets the demo of each of the N envs (encodes the unique ones once).
  void set_demos(const std::vector<const core::Demo*>& demos);
  /// Forgets the cached encoding (call after the actor's weights change).
  void invalidate() { valid_ = false; }
  /// Actions (N, A), inside the bounds, for observations (N, S); `attention`, if given, gets the
  /// last layer's (N, T).
  core::MatrixRF act(const core::MatrixRF& observations, bool deterministic,
                     torch::Tensor* attention = nullptr);

 private:
  models::Actor& actor_;
  models::ActionBounds bounds_;
  std::vector<const core::Demo*> demos_;
  models::DemoBatch batch_;
  models::DemoContext context_;
  bool valid_ = false;
};

}  // namespace itorl::algos
