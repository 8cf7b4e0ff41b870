#pragma once
// algos::SAC: soft actor-critic for any registered actor / critic pair (paper App. C.2):
// twin critics with targets, learned temperature, target values clipped as the reference does.

#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "algos/algorithm.h"
#include "algos/flat_parameters.h"
#include "algos/replay.h"
#include "models/networks.h"

namespace itorl::algos {

/// Every SAC hyper-parameter, defaults from the paper's Table 4 and the public reference.
struct SacOptions {
  double gamma = 0.99;     ///< discount γ
  double tau = 0.005;      ///< target update rate
  double actor_lr = 5e-5;  ///< learning rates (paper: 5e-5 for all, RMSprop)
  double critic_lr = 5e-5;
  double alpha_lr = 5e-5;
  double weight_decay = 1e-6;   ///< reference
  double initial_alpha = 0.2;   ///< initial temperature (reference)
  double target_entropy = 0.0;  ///< 0: -|A| (the usual heuristic)
  double target_clip = 200.0;   ///< target Q clipped to [-clip, clip] (reference); 0: off
  int batch_size = 256;         ///< paper
  /// "rmsprop" (the paper's and the reference's) or "adam" (plain SAC's usual choice: SB3,
  /// CleanRL, Haarnoja et al.); FlatOptimizer gives both exactly as torch's optimisers.
  std::string optimizer = "rmsprop";

  /// The valid interval of each numeric field (core::Config::set_ranges' form: "[lo, hi]",
  /// "(lo, hi]"), beside its default: what the config accepts for this section.
  static nlohmann::json ranges() {
    return {{"gamma", "[0, 1]"},           {"tau", "(0, 1]"},
            {"actor_lr", "(0, 10]"},       {"critic_lr", "(0, 10]"},
            {"alpha_lr", "(0, 10]"},       {"weight_decay", "[0, 1]"},
            {"initial_alpha", "(0, 1e6]"}, {"target_entropy", "[-1e6, 1e6]"},
            {"target_clip", "[0, 1e12]"},  {"batch_size", "[1, 1e7]"}};
  }
};
/// An Error naming the key if an option is out of its domain (sac.optimizer's choices).
void validate(const SacOptions& options);
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SacOptions, gamma, tau, actor_lr, critic_lr,
                                                alpha_lr, weight_decay, initial_alpha,
                                                target_entropy, target_clip, batch_size, optimizer)

/// Owns the networks and their optimisers. Not thread-safe.
class SAC : public Algorithm {
 public:
  /// `critics` (SAC's twin critics: two members, or more, the minimum taken over all) and
  /// `targets`, two ensembles of one architecture and size; the targets start as copies of the
  /// critics. The actor's actions are mapped into `bounds`, as the env's and the demos' actions
  /// are (models::sample_policy). `privileged_critic` (`critic.privileged`): the critics see
  /// the env's reward features (maze: true x, y) beside every visited and every demo state, the
  /// actor does not; the critics must then be built for S + F inputs (algos::critic_spec) and
  /// every batch carry its features (ReplayBuffer's store_features).
  SAC(std::shared_ptr<models::Actor> actor, std::shared_ptr<models::CriticEnsemble> critics,
      std::shared_ptr<models::CriticEnsemble> targets, int64_t action_dim, SacOptions options,
      models::ActionBounds bounds = {}, bool privileged_critic = false);

  /// The gradients of one update on `batch`: critics, actor and temperature from the same
  /// parameters. Every network encodes the batch's demos once. Returns the losses and statistics.
  std::map<std::string, double> compute_gradients(const Batch& batch) override;
  /// The optimiser steps, then the targets' soft update.
  void apply_gradients() override;
  /// The actor's, then the critics', then log α.
  std::vector<torch::Tensor> parameters() const override;
  /// Every gradient, in parameters() order, as one buffer.
  torch::Tensor gradient_buffer() const override { return flat_.grads(); }
  /// actor, critics, temperature (log α).
  std::vector<Section> sections() const override;
  /// Parameters, targets and the optimisers' averages.
  std::vector<torch::Tensor> state_buffers() const override;
  std::vector<std::string> stat_names() const override {
    return {"critic_loss", "actor_loss", "alpha", "q", "entropy"};
  }
  bool interacts() const override { return true; }

  models::Actor& actor() { return *actor_; }
  models::CriticEnsemble& critics() { return *critics_; }
  double alpha() const { return log_alpha_.exp().item<double>(); }
  int64_t updates() const override { return updates_; }
  const SacOptions& options() const { return options_; }
  bool privileged_critic() const { return privileged_; }

  /// Networks, optimisers, temperature and the update count. load() also reads checkpoints of
  /// itorl < 0.3, whose twin critics were separate modules (critic1, critic2, target1,
  /// target2): their weights are mapped into the ensembles' members and the RMSprop averages
  /// restart (a note on stderr says so).
  void save(torch::serialize::OutputArchive& archive) const override;
  void load(torch::serialize::InputArchive& archive) override;

 private:
  std::shared_ptr<models::Actor> actor_;
  std::shared_ptr<models::CriticEnsemble> critics_, targets_;
  torch::Tensor log_alpha_;
  // Actor, critics and log α in one buffer (sections 0, 1, 2), the targets in another of the
  // critics' layout: each optimiser step and the soft update are a few operations in all.
  FlatParameters flat_, target_flat_;
  FlatOptimizer actor_opt_, critic_opt_, alpha_opt_;
  SacOptions options_;
  models::ActionBounds bounds_;
  bool privileged_ = false;
  double target_entropy_;
  int64_t updates_ = 0;
};

}  // namespace itorl::algos
