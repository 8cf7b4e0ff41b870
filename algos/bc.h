#pragma once
// algos::BC: behaviour cloning of the demos' actions (TRANS-BC, paper Sec. 5.2): the mean
// squared error between the policy's deterministic action tanh(mean) and the expert's, on
// expert transitions only (no env interaction).

#include <memory>

#include <nlohmann/json.hpp>

#include "algos/algorithm.h"
#include "algos/flat_parameters.h"
#include "models/networks.h"

namespace itorl::algos {

struct BcOptions {
  double lr = 1e-4;            ///< RMSprop learning rate
  double weight_decay = 1e-6;  ///< as SAC's

  /// The valid interval of each numeric field (core::Config::set_ranges' form: "[lo, hi]",
  /// "(lo, hi]"), beside its default: what the config accepts for this section.
  static nlohmann::json ranges() { return {{"lr", "(0, 10]"}, {"weight_decay", "[0, 1]"}}; }
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(BcOptions, lr, weight_decay)

/// Owns the actor's optimiser. Not thread-safe.
class BC : public Algorithm {
 public:
  /// The actor's deterministic action is mapped into `bounds` (the expert's action space).
  BC(std::shared_ptr<models::Actor> actor, BcOptions options, models::ActionBounds bounds = {});
  std::map<std::string, double> compute_gradients(const Batch& batch) override;
  void apply_gradients() override;
  std::vector<torch::Tensor> parameters() const override { return actor_->parameters(); }
  torch::Tensor gradient_buffer() const override { return flat_.grads(); }
  std::vector<Section> sections() const override {
    return {{"actor", flat_.values(), flat_.grads()}};
  }
  std::vector<torch::Tensor> state_buffers() const override {
    return {flat_.values(), optimizer_.square_avg()};  // RMSprop: v only
  }
  std::vector<std::string> stat_names() const override { return {"bc_loss"}; }
  bool interacts() const override { return false; }
  int64_t updates() const override { return updates_; }
  void save(torch::serialize::OutputArchive& archive) const override;
  void load(torch::serialize::InputArchive& archive) override;
  /// The loss on `batch` without updating (dropout off).
  double loss(const Batch& batch);

 private:
  torch::Tensor compute_loss(const Batch& batch);
  std::shared_ptr<models::Actor> actor_;
  models::ActionBounds bounds_;
  FlatParameters flat_;  // the actor's parameters and gradients, one buffer each
  FlatOptimizer optimizer_;
  int64_t updates_ = 0;
};

}  // namespace itorl::algos
