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

/// Acting (no gradient, raw rows): for every row i, head by head, softmax(q_i kᵀ + bias) v under
/// the keys and values of demo demo[i]. q and out are (rows, h · hd) in the heads' order (a
/// layer's query before split_heads); keys and values (D, h, T, hd), fastest when they are the
/// layers' projections (a dense (D, T, h · hd) buffer seen per head; anything else is copied into
/// that layout first); bias (D, 1, 1, T) from attention_bias. out must not alias q.
void attend_rows(const float* q, int64_t rows, const int64_t* demo, const torch::Tensor& keys,
                 const torch::Tensor& values, const torch::Tensor& bias, float* out);

}  // namespace itorl::models
