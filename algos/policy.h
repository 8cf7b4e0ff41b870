#pragma once
// algos::DemoPolicy: acting with an actor in envs, each env under its own demo. The demos'
// encoding is computed once and reused for every step until the demos or the weights change,
// so a step costs only the query path.

#include <torch/torch.h>

#include <vector>

#include "core/demo.h"
#include "models/networks.h"

namespace itorl::algos {

class DemoPolicy {
 public:
  explicit DemoPolicy(models::Actor& actor) : actor_(actor) {}
  /// Sets the demo of each of the N envs (encodes the unique ones once).
  void set_demos(const std::vector<const core::Demo*>& demos);
  /// Forgets the cached encoding (call after the actor's weights change).
  void invalidate() { valid_ = false; }
  /// Actions (N, A) for observations (N, S); `attention`, if given, gets the last layer's (N, T).
  core::MatrixRF act(const core::MatrixRF& observations, bool deterministic,
                     torch::Tensor* attention = nullptr);

 private:
  models::Actor& actor_;
  std::vector<const core::Demo*> demos_;
  models::DemoBatch batch_;
  models::DemoContext context_;
  bool valid_ = false;
};

}  // namespace itorl::algos
