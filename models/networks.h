#pragma once
// models::Actor and models::Critic: the interfaces every architecture implements, so any
// architecture plugs into any algorithm (algos::SAC knows nothing else of them).

#include <torch/torch.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "models/demo_batch.h"

namespace itorl::models {

/// The box a policy acts in, per dimension: a = centre + half-width · tanh(u). Not given (the
/// default) or [-1, 1] everywhere: tanh(u) itself, bit for bit. The centre and half-widths are
/// tensors made once, here, not at every action.
class ActionBounds {
 public:
  ActionBounds() = default;
  /// `low` and `high` (A each, low < high); std::invalid_argument otherwise.
  ActionBounds(const std::vector<float>& low, const std::vector<float>& high);
  /// True when the bounds are [-1, 1] on every dimension (or not given).
  bool unit() const { return !centre_.defined(); }
  int64_t dims() const { return unit() ? 0 : centre_.size(0); }
  const torch::Tensor& centre() const { return centre_; }  // (A), undefined when unit()
  const torch::Tensor& half() const { return half_; }      // (A), undefined when unit()

 private:
  torch::Tensor centre_, half_;
};

/// What a network needs to know of the task: dimensions, and input normalisation measured on
/// the training demos.
struct ModelSpec {
  int64_t observation_dim = 0;          // S
  int64_t action_dim = 0;               // A
  int64_t task_param_dim = 0;           // W
  std::vector<float> observation_mean;  // (S)
  std::vector<float> observation_std;   // (S)
};

/// A network's encoding of the demos of a batch: computed once per batch (per update, or once
/// per demo at deployment) and reused by every forward call on that batch.
struct DemoContext {
  std::vector<torch::Tensor> keys;    // per attention layer (D, h, T, hd)
  std::vector<torch::Tensor> values;  // per attention layer (D, h, T, hd)
  torch::Tensor padding;              // (D, T) true where padded
  torch::Tensor bias;  // (D, 1, 1, T) additive attention mask (models::attention_bias)
  torch::Tensor task;  // (D, ·) task features (critics), may be undefined
  std::vector<torch::Tensor> extra;  // anything else an architecture keeps
  std::vector<DemoContext> members;  // CriticList: each member critic's own context
  /// A copy with every tensor detached (no gradient to the encoder).
  DemoContext detached() const;
};

/// The pre-squash Gaussian of a policy: a = tanh(mean + exp(log_std)·ε).
struct PolicyOutput {
  torch::Tensor mean;     // (B, A)
  torch::Tensor log_std;  // (B, A), clamped to [-20, 2]
};

class Actor : public torch::nn::Module {
 public:
  /// Encodes the batch's demos (D of them).
  virtual DemoContext encode(const DemoBatch& demos) = 0;
  /// The policy on observations (B, S), sample i acting under demo demos.index[i]. The
  /// observations may be a view of the caller's memory, valid during the call only: an actor
  /// that keeps them (a history) copies them. If
  /// `attention` is given it receives per layer the attention weights (B, T), averaged over heads.
  virtual PolicyOutput forward(const torch::Tensor& observations, const DemoContext& context,
                               const DemoBatch& demos,
                               std::vector<torch::Tensor>* attention = nullptr) = 0;
  /// Acting, without gradient (under c10::InferenceMode or torch::NoGradGuard): what forward()
  /// computes, within float rounding. An architecture may override it with a faster path for a
  /// few rows at a time (DaActor's raw rows); the default is forward().
  virtual PolicyOutput infer(const torch::Tensor& observations, const DemoContext& context,
                             const DemoBatch& demos) {
    return forward(observations, context, demos);
  }
};

class Critic : public torch::nn::Module {
 public:
  /// Encodes the demos; `policy_actions` (D, T, A) is the actor's action on every expert state.
  virtual DemoContext encode(const DemoBatch& demos, const torch::Tensor& policy_actions) = 0;
  /// Q(s, a) for observations (B, S) and actions (B, A): (B).
  virtual torch::Tensor forward(const torch::Tensor& observations, const torch::Tensor& actions,
                                const DemoContext& context, const DemoBatch& demos) = 0;
};

/// E critics of one architecture evaluated together: SAC's twin critics (and their targets) as
/// one module. An architecture may register a stacked implementation (its weights along a
/// leading ensemble dimension, one batched product per layer for all members: see
/// DaCriticEnsemble); any other critic is run member by member (CriticList). Either way member i is
/// the function a single critic with member i's weights computes (within float rounding).
class CriticEnsemble : public torch::nn::Module {
 public:
  /// E, the number of members.
  virtual int64_t size() const = 0;
  /// Encodes the demos for every member; `policy_actions` as Critic::encode.
  virtual DemoContext encode(const DemoBatch& demos, const torch::Tensor& policy_actions) = 0;
  /// Every member's Q(s, a): (E, B).
  virtual torch::Tensor forward(const torch::Tensor& observations, const torch::Tensor& actions,
                                const DemoContext& context, const DemoBatch& demos) = 0;
  /// A new single critic of the members' architecture and options (random weights).
  virtual std::shared_ptr<Critic> make_member() const = 0;
  /// Member i's parameters and buffers from `from`, a single critic made by make_member() (or
  /// with its names and shapes); an Error naming the parameter otherwise.
  virtual void load_member(int64_t i, const Critic& from) = 0;
  /// Member i's parameters and buffers into `to` (made by make_member()).
  virtual void store_member(int64_t i, Critic& to) const = 0;
};

/// The generic ensemble: E single critics registered as submodules "0", "1", ..., run one after
/// the other, their contexts in DemoContext::members.
class CriticList : public CriticEnsemble {
 public:
  /// `members` (at least one) made by `factory`, which make_member() calls again.
  CriticList(std::vector<std::shared_ptr<Critic>> members,
             std::function<std::shared_ptr<Critic>()> factory);
  int64_t size() const override { return static_cast<int64_t>(members_.size()); }
  DemoContext encode(const DemoBatch& demos, const torch::Tensor& policy_actions) override;
  torch::Tensor forward(const torch::Tensor& observations, const torch::Tensor& actions,
                        const DemoContext& context, const DemoBatch& demos) override;
  std::shared_ptr<Critic> make_member() const override { return factory_(); }
  void load_member(int64_t i, const Critic& from) override;
  void store_member(int64_t i, Critic& to) const override;

 private:
  std::vector<std::shared_ptr<Critic>> members_;
  std::function<std::shared_ptr<Critic>()> factory_;
};

/// Copies parameters and buffers by name from `from` into `to`: each of `to`'s must exist in
/// `from` with the same shape (an Error naming it otherwise).
void copy_by_name(const torch::nn::Module& from, torch::nn::Module& to);

/// A squashed-Gaussian sample: action = tanh(u), u ~ N(mean, std) (the mean when deterministic),
/// mapped into the bounds, and log π of tanh(u) with the tanh correction. The bounds' constant
/// Jacobian is left out of log_prob (as Spinning Up does), so SAC's target entropy keeps its
/// meaning on [-1, 1]^A whatever the bounds. action (B, A), log_prob (B).
struct Sample {
  torch::Tensor action;
  torch::Tensor log_prob;
};
Sample sample_policy(const PolicyOutput& policy, bool deterministic,
                     const ActionBounds& bounds = {});
/// The same with the Gaussian noise ε given: u = mean + std · ε, ε (B, A).
Sample sample_policy(const PolicyOutput& policy, const torch::Tensor& noise,
                     const ActionBounds& bounds = {});
/// tanh(u) mapped into `bounds`: (B, A) → (B, A).
torch::Tensor squash(const torch::Tensor& u, const ActionBounds& bounds = {});

/// Number of scalar parameters of a module.
int64_t parameter_count(const torch::nn::Module& module);

}  // namespace itorl::models
