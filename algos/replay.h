#pragma once
// algos::ReplayBuffer: a ring buffer per training demo; a batch draws K demos × n transitions,
// a share of them expert transitions of the same demos (paper App. C.2).

#include <torch/torch.h>

#include <vector>

#include <nlohmann/json.hpp>

#include "algos/imitator_reward.h"
#include "core/demo.h"
#include "core/rng.h"
#include "models/demo_batch.h"

namespace itorl::algos {

/// One SAC batch, samples grouped by demo (demo d's samples at rows d·n .. d·n + n - 1).
struct Batch {
  models::DemoBatch demos;
  torch::Tensor observations;       // (B, S)
  torch::Tensor actions;            // (B, A)
  torch::Tensor rewards;            // (B)
  torch::Tensor next_observations;  // (B, S)
  torch::Tensor terminated;         // (B) 1 where the episode ended inside the MDP (no bootstrap)
  /// (B, F) the env's reward features at s and s' (maze: true x, y), for a privileged critic;
  /// undefined unless the buffer stores them.
  torch::Tensor features, next_features;
  /// Optional (2, B, A): the policy's Gaussian noise ε for the next action and for π(s), so an
  /// update is a function of its batch alone (tests of data-parallel equivalence split it with
  /// the samples). Undefined: SAC draws it from torch's generator.
  torch::Tensor noise;
};

struct ReplayOptions {
  int64_t size = 100000;        ///< transitions in all (paper 1e5), split evenly over the demos
  int64_t min_per_demo = 1000;  ///< but at least this many per demo
  int demos_per_batch = 5;      ///< K (paper: 5 buffers)
  double demo_fraction = 0.2;   ///< share of expert transitions in a batch (paper: 20 %)
  /// > 0: every demo's ring holds this many, whatever `size` says (the public reference keeps
  /// 1e5 per task, so in practice nothing is evicted); rings grow as they fill, so memory is
  /// what was collected. 0: `size` split over the demos.
  int64_t per_demo = 0;

  /// The valid interval of each numeric field (core::Config::set_ranges' form: "[lo, hi]",
  /// "(lo, hi]"), beside its default: what the config accepts for this section.
  static nlohmann::json ranges() {
    return {{"size", "[1, 1e11]"},
            {"min_per_demo", "[1, 1e10]"},
            {"demos_per_batch", "[1, 1e6]"},
            {"demo_fraction", "[0, 1]"},
            {"per_demo", "[0, 1e10]"}};
  }
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ReplayOptions, size, min_per_demo, demos_per_batch,
                                                demo_fraction, per_demo)

/// Not thread-safe. The demos are not owned and must outlive the buffer.
class ReplayBuffer {
 public:
  /// `store_features`: every transition also keeps the env's reward features (F) at its state
  /// and next state, and batches carry them (a privileged critic's input, `critic.privileged`).
  ReplayBuffer(const std::vector<const core::Demo*>& demos, const ReplayOptions& options,
               const ImitatorReward& reward, bool store_features = false);

  /// Stores a transition of demo `demo` (index into the demos given at construction);
  /// `features` and `next_features` (F values each) are required when the buffer stores them
  /// and ignored otherwise.
  void add(int demo, const float* observation, const float* action, float reward,
           const float* next_observation, bool terminated, const float* features = nullptr,
           const float* next_features = nullptr);
  /// K demos (of those with data) × n = batch / K samples, ⌈demo_fraction · n⌉ of each demo's
  /// from its expert transitions. `expert_only` (behaviour cloning): K of all the demos, every
  /// sample an expert transition.
  /// `demos` > 0 draws that many demos instead of demos_per_batch (a data-parallel rank's share
  /// of them), batch_size / demos samples each.
  Batch sample(int batch_size, core::Rng& rng, bool expert_only = false, int demos = 0) const;

  int64_t size() const;  ///< transitions stored (all demos)
  int64_t capacity_per_demo() const { return capacity_; }
  int demos() const { return static_cast<int>(buffers_.size()); }
  bool stores_features() const { return F_ > 0; }
  int64_t feature_dim() const { return F_; }  ///< F of the features stored, 0 if none

  /// The whole content, for checkpoints.
  void save(torch::serialize::OutputArchive& archive) const;
  void load(torch::serialize::InputArchive& archive);

 private:
  // Rows are allocated as the ring fills (doubling, up to the capacity) and kept.
  struct Ring {
    std::vector<float> observations, actions, rewards, next_observations, terminated;
    std::vector<float> features, next_features;  // empty unless stored
    void reserve_rows(int64_t rows, int64_t S, int64_t A, int64_t F);
    int64_t next = 0, count = 0;
  };
  struct Expert {
    torch::Tensor observations, actions, rewards, next_observations, terminated;  // (T, ·)
    torch::Tensor features, next_features;  // (T, F), undefined unless stored
  };
  std::vector<const core::Demo*> demos_;
  std::vector<Ring> buffers_;
  std::vector<Expert> expert_;
  ReplayOptions options_;
  int64_t capacity_ = 0, S_ = 0, A_ = 0, F_ = 0;  // F_ 0: features not stored
};

}  // namespace itorl::algos
