#pragma once
// algos::Algorithm: what the trainer asks of a learning algorithm (SAC, BC): updates on replay
// batches, the statistics it reports, and its state for checkpoints.

#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

#include "algos/replay.h"

namespace itorl::algos {

class Algorithm {
 public:
  virtual ~Algorithm() = default;
  /// One update; returns the statistics named by stat_names().
  virtual std::map<std::string, double> update(const Batch& batch) = 0;
  /// The statistics update() returns (the metrics.csv columns it adds).
  virtual std::vector<std::string> stat_names() const = 0;
  /// True if it learns from the env (the trainer collects); false: from the demos alone.
  virtual bool interacts() const = 0;
  virtual int64_t updates() const = 0;
  /// Networks, optimisers and counters.
  virtual void save(torch::serialize::OutputArchive& archive) const = 0;
  virtual void load(torch::serialize::InputArchive& archive) = 0;
};

}  // namespace itorl::algos
