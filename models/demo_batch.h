#pragma once
// models::DemoBatch: the unique demos of a batch and how the batch's samples map onto them.
//
// A demo is encoded once per batch, never once per sample: keys and values are projected for D
// demos, and attention runs per group of samples as one batched product over (demo, head):
// (D, h, n, hd) × (D, h, hd, T) (ARCHITECTURE.md). Samples keep a grouped layout (D, n, ·)
// through the whole network; only the output is scattered back to the B samples.

#include <torch/torch.h>

#include <vector>

#include "core/demo.h"

namespace itorl::models {

struct DemoBatch {
  torch::Tensor states;      // (D, T, S) expert observations s_0..s_{T-1}, zero-padded
  torch::Tensor actions;     // (D, T, A) expert actions, zero-padded
  torch::Tensor padding;     // (D, T) bool, true where padded
  torch::Tensor task_param;  // (D, W) ω
  torch::Tensor features;    // (D, T, F) the demo states' reward features (maze: true x, y)
  torch::Tensor index;       // (B) long: the demo (0..D-1) of each sample
  torch::Tensor slots;       // (B) long: the sample's place in the grouped layout, d·n + j
  int64_t group_size = 0;    // n: samples per demo in the grouped layout (the largest group)
  bool contiguous = false;   // samples already sorted by demo in equal groups: slots = arange(B)

  int64_t demos() const { return states.size(0); }
  int64_t samples() const { return index.size(0); }
  /// (B, ...) → (D, n, ...): each sample to its demo's group (padded slots are zero).
  torch::Tensor group(const torch::Tensor& x) const;
  /// (D, n, ...) → (B, ...).
  torch::Tensor ungroup(const torch::Tensor& x) const;
  /// The same demos with every demo state as a sample (n = T, index d for each of its steps):
  /// the critic's values need the actor's action on every expert state.
  DemoBatch over_demo_states() const;
  /// The same demos for other samples: sample i acting under demo index[i] (B' entries in
  /// [0, D)), grouped anew. One pass over several sample sets at once: a network's forward on
  /// the rows of each, concatenated, under this batch's demo encoding.
  DemoBatch with_index(const torch::Tensor& index) const;
  /// The same demos and samples, every demo state with its features as F more columns
  /// (D, T, S + F): what a privileged critic sees of the demos.
  DemoBatch with_features() const;
};

/// Builds a batch over `demos` (the unique demos, D) for samples whose demo is `sample_demo`
/// (B entries in [0, D)). Demos may differ in length and are padded to the longest.
DemoBatch make_demo_batch(const std::vector<const core::Demo*>& demos,
                          const std::vector<int64_t>& sample_demo);

/// The naive layout for tests and comparisons: every sample its own "demo" (D = B), gathering
/// keys and values out to every sample as the public reference does.
DemoBatch per_sample(const DemoBatch& batch);

}  // namespace itorl::models
