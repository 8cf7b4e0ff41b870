#pragma once
// The demo-attention (DA) actor and critic of DAAC (paper Sec. 4.2, Fig. 3, App. C, Fig. 9).

#include <nlohmann/json.hpp>

#include "models/ensemble_layers.h"
#include "models/layers.h"
#include "models/networks.h"

namespace itorl::models {

/// DA actor sizes; defaults as the paper's Table 4 and the public reference (64 heads).
struct DaActorOptions {
  int64_t embed = 128;         ///< embedding dimension
  int64_t heads = 64;          ///< attention heads (reference: 64 for the actor)
  int64_t encoder_layers = 3;  ///< K: encoder blocks for states and for actions
  int64_t cross_layers = 6;    ///< N: cross-attention layers
  int64_t feed_forward = 256;  ///< hidden units of every feed-forward block
  double dropout = 0.1;
  /// What the attention's values encode per demo step: "action" (the paper's text: the demo's
  /// actions) or "state_action" (the public reference: the normalised demo state and its action,
  /// so the output can correct towards the matched demo state rather than recall it per task).
  std::string values = "action";
  /// The layers' fused path (models/fused_layers.h: a linear layer with its bias and activation,
  /// an add & norm with its product and dropout, each one BLAS pass and one autograd node) instead
  /// of torch's operator-by-operator path (false). The same function (within 1e-5), parameters
  /// and checkpoints either way; fused is 1.2x faster per update at the studies' sizes.
  bool fused = true;
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(DaActorOptions, embed, heads, encoder_layers,
                                                cross_layers, feed_forward, dropout, values, fused)

/// DA critic sizes; defaults as the paper (4 + 4 layers, 128-d) and the reference (16 heads,
/// task parameter embedded to 16).
struct DaCriticOptions {
  int64_t embed = 128;
  int64_t heads = 16;
  int64_t encoder_layers = 4;
  int64_t cross_layers = 4;
  int64_t feed_forward = 256;
  int64_t task_embed = 16;  ///< ω embedding joined before the output MLP
  int64_t hidden = 256;     ///< output MLP hidden units
  double dropout = 0.1;
  /// "paper" (Fig. 9: the query encodes (visited state, action), keys and values have their own
  /// encoders) or "reference" (the public reference's critic: query and keys through one
  /// shared state encoder, the value tokens through `encoder_layers` self-attention blocks
  /// over the demo's steps, the action joining after the attention, before the output MLP).
  std::string layout = "paper";
  bool fused = true;  ///< as DaActorOptions::fused
};
/// JSON with every field; missing keys keep their defaults.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(DaCriticOptions, embed, heads, encoder_layers,
                                                cross_layers, feed_forward, task_embed, hidden,
                                                dropout, layout, fused)

/// Observation normalisation (x - mean) / std as module buffers (saved in checkpoints).
class Normalizer : public torch::nn::Module {
 public:
  explicit Normalizer(const ModelSpec& spec);
  torch::Tensor forward(const torch::Tensor& observations) const;  // (..., S)
  /// The same on raw rows: x (rows, S) → y (rows, S), as forward() rounds it.
  void forward_rows(const float* x, int64_t rows, float* y) const;
  int64_t dims() const { return mean_.numel(); }  ///< S

 private:
  torch::Tensor mean_, inv_std_;
};

/// Keys: the shared state encoder on expert states; values: the value encoder on expert actions
/// (or expert states and actions, DaActorOptions::values); query: the shared state encoder on the
/// visited state, refined by N cross-attention layers (each layer's output is the next one's
/// query); a Gaussian head with tanh squashing.
class DaActor : public Actor {
 public:
  DaActor(const ModelSpec& spec, const DaActorOptions& options);
  DemoContext encode(const DemoBatch& demos) override;
  PolicyOutput forward(const torch::Tensor& observations, const DemoContext& context,
                       const DemoBatch& demos,
                       std::vector<torch::Tensor>* attention = nullptr) override;
  /// With `fused`, in evaluation mode and for at most 64 rows (acting: a few envs at a time): the
  /// query path on raw rows (fused::rows, attend_rows), no tensor per layer; otherwise forward().
  PolicyOutput infer(const torch::Tensor& observations, const DemoContext& context,
                     const DemoBatch& demos) override;

 private:
  std::shared_ptr<Normalizer> normalizer_;
  TokenEncoder state_encoder_{nullptr}, action_encoder_{nullptr};
  std::vector<DemoAttentionLayer> layers_;
  torch::nn::Linear head_{nullptr};
  int64_t action_dim_;
  bool state_values_;  // values = "state_action"
  bool fused_;
};

/// Keys: expert states; values: (expert state, the actor's action on it, expert action); query:
/// (visited state, action); ω embedded and joined before the output MLP. DaCriticOptions::layout
/// "reference": the query is the visited state through the keys' encoder, the values attend to
/// each other first, and the action joins ω before the output MLP.
class DaCritic : public Critic {
 public:
  DaCritic(const ModelSpec& spec, const DaCriticOptions& options);
  DemoContext encode(const DemoBatch& demos, const torch::Tensor& policy_actions) override;
  torch::Tensor forward(const torch::Tensor& observations, const torch::Tensor& actions,
                        const DemoContext& context, const DemoBatch& demos) override;

 private:
  std::shared_ptr<Normalizer> normalizer_;
  TokenEncoder key_encoder_{nullptr}, value_encoder_{nullptr}, query_encoder_{nullptr};
  std::vector<DemoAttentionLayer> value_attention_;  // layout "reference": over the value tokens
  std::vector<DemoAttentionLayer> layers_;
  TaskHead head_{nullptr};
  bool reference_ = false;
};

/// Checks DaCriticOptions::layout; an Error naming `layout` otherwise. True for "reference".
bool reference_layout(const DaCriticOptions& options);

/// E DaCritics as one stacked module (the DA critic's registered ensemble): every layer one
/// batched product for all members, the shared inputs (normalised expert states and actions,
/// the visited state and action) encoded once and broadcast. Member i computes what a DaCritic
/// with member i's weights computes; parameter "x" is (E, <DaCritic's "x">).
class DaCriticEnsemble : public CriticEnsemble {
 public:
  DaCriticEnsemble(const ModelSpec& spec, const DaCriticOptions& options, int64_t members);
  int64_t size() const override { return members_; }
  DemoContext encode(const DemoBatch& demos, const torch::Tensor& policy_actions) override;
  torch::Tensor forward(const torch::Tensor& observations, const torch::Tensor& actions,
                        const DemoContext& context, const DemoBatch& demos) override;
  std::shared_ptr<Critic> make_member() const override;
  void load_member(int64_t i, const Critic& from) override;
  void store_member(int64_t i, Critic& to) const override;

 private:
  ModelSpec spec_;
  DaCriticOptions options_;
  int64_t members_;
  std::shared_ptr<Normalizer> normalizer_;
  EnsembleTokenEncoder key_encoder_{nullptr}, value_encoder_{nullptr}, query_encoder_{nullptr};
  std::vector<EnsembleAttentionLayer> value_attention_;
  std::vector<EnsembleAttentionLayer> layers_;
  EnsembleTaskHead head_{nullptr};
  bool reference_ = false;
};

}  // namespace itorl::models
