#pragma once
// The demo-attention networks' layers as a few fused passes over BLAS, each pass one autograd
// node with a hand-written backward (issue 47). torch's own path runs an update of the reduced
// networks as about 10,000 operator calls, each with the dispatcher's and autograd's
// bookkeeping, and every element-wise step (bias, activation, dropout, residual, layer norm)
// reading and writing memory once more; here a linear layer with its bias and activation is
// one call, and a layer's add & norm (with the product before it and its dropout) another.
//
// Parameters stay torch's (the modules own them, the optimisers step them, checkpoints save
// them): these functions read the same weight tensors and return gradients for them. Every
// layer that uses them keeps torch's path beside them (`fused` false), and tests hold the two
// within 1e-5 (tests/test_fused_layers.cpp).
//
// Shapes: one network's weight is (out, in) and bias (out), and x is (..., in); a stacked
// ensemble's weight is (E, out, in), bias (E, out), and x is (E, ..., in), member by member, or a
// broadcast view of one input for every member (stride 0 on the first dimension: read once per
// member, its gradient summed). Float32 on the CPU.

#include <torch/torch.h>

namespace itorl::models::fused {

/// act(scale · (x Wᵀ + b)); `leaky`: LeakyReLU with slope 0.01 (torch's default) as act, else
/// none. Returns (..., out) for one network, (E, ..., out) for an ensemble.
torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias,
                     bool leaky, double scale = 1.0);

/// An ensemble's linear layer on one input shared by every member: x (..., in) → (E, ..., out),
/// as linear(x expanded to (E, ..., in)) without the expand's copy and sum.
torch::Tensor linear_shared(const torch::Tensor& x, const torch::Tensor& weight,
                            const torch::Tensor& bias, bool leaky);

/// LayerNorm(x + Dropout(h Wᵀ + b)) · γ + β over the last dimension (eps 1e-5): the second half
/// of a feed-forward block (h its hidden activations) and an attention layer's add & norm (h the
/// attended values). γ, β: (dim), or (E, dim) for an ensemble; x (..., dim) and h (..., in), or
/// (E, ...) for an ensemble. In training with dropout > 0 the mask is drawn as torch's dropout
/// draws it (bernoulli_(1 - p) over a tensor of the product's shape, from the default
/// generator), so both paths drop the same units from the same generator state.
torch::Tensor residual_norm(const torch::Tensor& x, const torch::Tensor& h,
                            const torch::Tensor& weight, const torch::Tensor& bias,
                            const torch::Tensor& gamma, const torch::Tensor& beta, double dropout,
                            bool training);

// ---- acting: no gradient, raw rows ------------------------------------------------------------
//
// One action for a few observations under a cached demo encoding is about a hundred small
// operator calls on torch's path (each a tensor allocation and a dispatch) around very little
// arithmetic. These kernels run one network's layer (2-D weight, contiguous) on raw row-major
// buffers the caller owns: no tensor is made, no graph recorded, one row goes through sgemv (no
// packing of the weight). The same arithmetic as linear() and residual_norm() in evaluation
// (no dropout); they record their work with add_flops as those do.
namespace rows {

/// y (rows, out) ← act(scale · (x Wᵀ + b)), x (rows, in). y must not alias x.
void linear(const float* x, int64_t rows, const torch::Tensor& weight, const torch::Tensor& bias,
            bool leaky, float scale, float* y);

/// y (rows, dim) ← LayerNorm(x + h Wᵀ + b) · γ + β, x (rows, dim), h (rows, in); `scratch` holds
/// rows · dim floats. y must alias none of x, h and scratch.
void residual_norm(const float* x, const float* h, int64_t rows, const torch::Tensor& weight,
                   const torch::Tensor& bias, const torch::Tensor& gamma, const torch::Tensor& beta,
                   float* scratch, float* y);

}  // namespace rows

}  // namespace itorl::models::fused
