#pragma once
// The core of every demo-attention layer, softmax(q kᵀ + bias) v, as one operator with its own
// backward: a loop of BLAS products over the (demo, head) groups.
//
// Why not torch::matmul: Debian's libtorch has no MKL, so its CPU bmm splits every batch into
// select / as_strided / resolve_conj / addmm per group, and the score tensor then passes through
// a separate add, softmax and (backward) five more batched products and the softmax's backward.
// At the reduced sizes that loop was a fifth of an update's ~23,000 operator calls
// (benchmarks/RESULTS.md, "Where an update's time goes"); here it is one call forward and one
// backward, with the scores never leaving the group's cache.

#include <torch/torch.h>

namespace itorl::models {

/// softmax(q kᵀ + bias) v over every leading index. q (..., n, d); keys and values (..., T, d)
/// with the same or broadcastable leading dimensions; bias broadcastable to (..., 1, T) (the
/// padding of attention_bias, constant: it gets no gradient). Float32 only. Returns (..., n, d);
/// `weights`, if given, receives the softmax (..., n, T) (no gradient flows through it).
/// Gradients reach q, keys and values; no double backward.
torch::Tensor attend(const torch::Tensor& q, const torch::Tensor& keys, const torch::Tensor& values,
                     const torch::Tensor& bias, torch::Tensor* weights = nullptr);

}  // namespace itorl::models
