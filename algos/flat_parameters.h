#pragma once
// algos::FlatParameters and algos::FlatOptimizer (RMSprop or Adam): an algorithm's parameters and
// their gradients each in one contiguous buffer, so that an optimiser step, a target's soft update
// and the all-reduce of data-parallel training are a few operations over the whole buffer rather
// than a few per tensor (about 100 tensors per network).

#include <torch/torch.h>

#include <string>
#include <vector>

namespace itorl::algos {

/// The parameters given (in their order, each at a fixed offset) become views of one value
/// buffer, and their .grad views of one gradient buffer; values are kept. Autograd then
/// accumulates straight into the gradient buffer. Sections (consecutive ranges of the
/// parameters, such as the actor's and the critics') are narrow views of both buffers.
class FlatParameters {
 public:
  FlatParameters() = default;
  /// `params` must be distinct float32 tensors; `sections` the number of parameters in each
  /// section, in order, summing to params.size() (empty: one section of all).
  explicit FlatParameters(std::vector<torch::Tensor> params, std::vector<size_t> sections = {},
                          bool with_grads = true);

  const torch::Tensor& values() const { return values_; }  // (N)
  const torch::Tensor& grads() const { return grads_; }    // (N), undefined without gradients
  int64_t numel() const { return values_.defined() ? values_.numel() : 0; }
  size_t sections() const { return section_begin_.size(); }
  torch::Tensor section_values(size_t k) const;
  torch::Tensor section_grads(size_t k) const;
  const std::vector<torch::Tensor>& params() const { return params_; }

  /// Zeroes the gradient buffer (every parameter's .grad).
  void zero_grad();
  /// Re-attaches every parameter whose data or .grad was replaced (torch's Module::load sets
  /// new storage into each parameter): its current values are copied into the buffer first.
  void rebind();
  /// True while every parameter and .grad is a view of the buffers.
  bool attached() const;

 private:
  std::vector<torch::Tensor> params_;
  std::vector<int64_t> offsets_;                       // per parameter
  std::vector<int64_t> section_begin_, section_size_;  // in elements
  torch::Tensor values_, grads_;
};

/// One optimiser over a flat range, stepping in place into buffers made once (a handful of
/// operations per step however many tensors the range holds). With g the gradient plus
/// weight_decay · θ (L2, as torch's optimisers add it):
/// - RMSprop as torch::optim::RMSprop computes it (not centred, no momentum; α 0.99, ε 1e-8):
///   v ← α v + (1 - α) g², θ ← θ - lr g / (√v + ε). The paper's optimiser.
/// - Adam as torch::optim::Adam computes it (β 0.9, 0.999, ε 1e-8, no amsgrad): m ← β₁ m + (1 - β₁)
/// g,
///   v ← β₂ v + (1 - β₂) g², θ ← θ - lr/(1 - β₁ᵗ) · m / (√v / √(1 - β₂ᵗ) + ε). Plain SAC's usual
///   one.
class FlatOptimizer {
 public:
  enum class Kind { kRMSprop, kAdam };
  /// "rmsprop" or "adam"; otherwise an Error naming `field` and the choices.
  static Kind kind_from(const std::string& name, const std::string& field);
  static const char* name(Kind kind) { return kind == Kind::kAdam ? "adam" : "rmsprop"; }

  FlatOptimizer() = default;
  FlatOptimizer(torch::Tensor values, torch::Tensor grads, double lr, double weight_decay,
                Kind kind = Kind::kRMSprop);
  void step();
  /// The averages ("square_avg", and "exp_avg" for Adam) and the step count ("steps").
  void save(torch::serialize::OutputArchive& archive) const;
  /// An Error naming the field if a saved average has another size, or if the archive is of
  /// the other kind (an Adam state loaded into RMSprop or the reverse).
  void load(torch::serialize::InputArchive& archive);
  /// Restarts the averages (m = v = 0) and the step count.
  void reset();
  Kind kind() const { return kind_; }
  int64_t steps() const { return steps_; }
  const torch::Tensor& square_avg() const { return square_avg_; }
  /// Adam's first moment; undefined for RMSprop.
  const torch::Tensor& exp_avg() const { return exp_avg_; }
  /// Every buffer a step depends on besides the values: v, and m for Adam.
  std::vector<torch::Tensor> state() const;

 private:
  Kind kind_ = Kind::kRMSprop;
  torch::Tensor values_, grads_, square_avg_, exp_avg_;
  torch::Tensor decayed_, denominator_;  // the step's g and its denominator, allocated once
  double lr_ = 0, weight_decay_ = 0;
  int64_t steps_ = 0;
};

}  // namespace itorl::algos
