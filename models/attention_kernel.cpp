#include "models/attention_kernel.h"

#include "models/blas.h"
#include "models/flop_counter.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <utility>
#include <vector>

namespace itorl::models {
namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

/// Below this many multiply-adds, or with an inner dimension this short, a product runs as plain
/// loops: a BLAS call's own cost (argument checks, packing) is then larger than the product (the
/// paper's actor has 64 heads of dimension 2).
constexpr int64_t kSmallProduct = 4096;

/// C (M×N) = op(A) op(B), all row-major with row strides lda, ldb, ldc: the column-major BLAS
/// computes Cᵀ = op(B)ᵀ op(A)ᵀ on the same memory.
void gemm(bool trans_a, bool trans_b, int64_t M, int64_t N, int64_t K, const float* A, int64_t lda,
          const float* B, int64_t ldb, float* C, int64_t ldc) {
  if (M * N * K <= kSmallProduct) {
    const auto a = [&](int64_t i, int64_t p) { return trans_a ? A[p * lda + i] : A[i * lda + p]; };
    if (trans_b) {  // C[i][j] = Σ_p op(A)[i][p] B[j][p]: dot products of rows
      for (int64_t i = 0; i < M; ++i)
        for (int64_t j = 0; j < N; ++j) {
          const float* b = B + j * ldb;
          float sum = 0;
          for (int64_t p = 0; p < K; ++p) sum += a(i, p) * b[p];
          C[i * ldc + j] = sum;
        }
    } else {  // C[i][·] = Σ_p op(A)[i][p] B[p][·]: rows of B scaled and summed
      for (int64_t i = 0; i < M; ++i) {
        float* c = C + i * ldc;
        std::fill(c, c + N, 0.0f);
        for (int64_t p = 0; p < K; ++p) {
          const float s = a(i, p);
          const float* b = B + p * ldb;
          for (int64_t j = 0; j < N; ++j) c[j] += s * b[j];
        }
      }
    }
    return;
  }
  blas::gemm(trans_a, trans_b, M, N, K, 1.0f, A, lda, B, ldb, 0.0f, C, ldc);
}

/// Where each group's (rows × d) matrix starts in a tensor whose last dimension is dense, in the
/// row-major order of its leading dimensions (broadcast dimensions have stride 0), and the stride
/// between its rows.
struct Groups {
  std::vector<int64_t> offset;
  int64_t row_stride = 0;
};

Groups groups_of(const torch::Tensor& t) {
  const int64_t lead = t.dim() - 2;
  int64_t G = 1;
  for (int64_t i = 0; i < lead; ++i) G *= t.size(i);
  Groups g;
  g.offset.resize(static_cast<size_t>(G));
  // One row: BLAS still wants a leading dimension of at least the row's length.
  g.row_stride = t.size(-2) == 1 ? std::max<int64_t>(1, t.size(-1)) : t.stride(-2);
  for (int64_t flat = 0; flat < G; ++flat) {
    int64_t rest = flat, off = 0;
    for (int64_t i = lead - 1; i >= 0; --i) {
      off += (rest % t.size(i)) * t.stride(i);
      rest /= t.size(i);
    }
    g.offset[static_cast<size_t>(flat)] = off;
  }
  return g;
}

/// The last dimension dense (a BLAS row), else a contiguous copy.
torch::Tensor dense_rows(const torch::Tensor& t) {
  const bool rows = t.size(-1) == 1 || t.stride(-1) == 1;
  const bool apart = t.size(-2) == 1 || t.stride(-2) >= t.size(-1);
  return rows && apart ? t : t.contiguous();
}

// The exponential and the softmax below are compiled without trapping math: it changes no result
// (nothing here enables floating-point exceptions) and lets GCC turn the selects into vector
// blends, so that the loop over a row's scores becomes vector code: eight lanes on a machine
// with AVX2, four on any other x86-64 (target_clones: GCC compiles both and picks at load time).
#pragma GCC push_options
#pragma GCC optimize("no-trapping-math")

/// exp(x) for x ≤ 0 (a softmax's shifted scores) as plain arithmetic that the compiler turns into
/// vector instructions on any x86-64 (std::exp is a library call per element): x = k·ln 2 + r,
/// |r| ≤ ln 2 / 2, exp(r) by Cephes' degree-6 polynomial, 2^k from the exponent bits; within
/// 1e-7 relative of exp. Below -87 (the padding's -1e9 included) the result is 0.
inline float exp_nonpositive(float x) {
  const float xc = x < -87.0f ? -87.0f : x;  // no std:: calls here: they would not inline
  // k = round(xc / ln 2): adding 1.5·2²³ rounds to an integer and leaves it in the low mantissa
  // bits of t, where the exponent below reads it without a float-to-int conversion.
  const float t = xc * 1.44269504088896341f + 12582912.0f;
  const float k = t - 12582912.0f;
  const float r = (xc - k * 0.693359375f) + k * 2.12194440e-4f;  // Cody-Waite: ln 2 in two parts
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const float y = p * r * r + r + 1.0f;
  int32_t bits;
  std::memcpy(&bits, &t, sizeof bits);
  bits = (bits - 0x4B400000 + 127) * (1 << 23);  // 2^k's exponent field
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return x < -87.0f ? 0.0f : y * scale;
}

// Reductions over a row in kLanes independent partial results: one running maximum or sum would
// chain every element to the previous one (four cycles each), while the lanes become one vector.
constexpr int64_t kLanes = 8;

/// Row by row, in place: s ← softmax(s + bias).
__attribute__((target_clones("avx2", "default"))) void softmax_rows(float* s, const float* bias,
                                                                    int64_t rows, int64_t T) {
  const int64_t body = T / kLanes * kLanes;
  for (int64_t r = 0; r < rows; ++r) {
    float* row = s + r * T;
    float top[kLanes];
    for (int64_t l = 0; l < kLanes; ++l) top[l] = -INFINITY;
    for (int64_t t = 0; t < body; t += kLanes)
      for (int64_t l = 0; l < kLanes; ++l) {
        const float x = row[t + l] += bias[t + l];
        top[l] = x > top[l] ? x : top[l];
      }
    for (int64_t t = body; t < T; ++t) {
      const float x = row[t] += bias[t];
      top[0] = x > top[0] ? x : top[0];
    }
    float m = top[0];
    for (int64_t l = 1; l < kLanes; ++l) m = top[l] > m ? top[l] : m;
    float sum[kLanes] = {};
    for (int64_t t = 0; t < body; t += kLanes)
      for (int64_t l = 0; l < kLanes; ++l) sum[l] += row[t + l] = exp_nonpositive(row[t + l] - m);
    for (int64_t t = body; t < T; ++t) sum[0] += row[t] = exp_nonpositive(row[t] - m);
    float total = 0;
    for (int64_t l = 0; l < kLanes; ++l) total += sum[l];
    const float inv = 1.0f / total;
    for (int64_t t = 0; t < T; ++t) row[t] *= inv;
  }
}

/// Row by row, in place: d ← w ∘ (d − Σ_t d w), the softmax's backward (d: the weights' gradient).
__attribute__((target_clones("avx2", "default"))) void softmax_backward_rows(float* d,
                                                                             const float* w,
                                                                             int64_t rows,
                                                                             int64_t T) {
  const int64_t body = T / kLanes * kLanes;
  for (int64_t r = 0; r < rows; ++r) {
    float* row = d + r * T;
    const float* wr = w + r * T;
    float dot[kLanes] = {};
    for (int64_t t = 0; t < body; t += kLanes)
      for (int64_t l = 0; l < kLanes; ++l) dot[l] += row[t + l] * wr[t + l];
    for (int64_t t = body; t < T; ++t) dot[0] += row[t] * wr[t];
    float total = 0;
    for (int64_t l = 0; l < kLanes; ++l) total += dot[l];
    for (int64_t t = 0; t < T; ++t) row[t] = wr[t] * (row[t] - total);
  }
}

/// One query row against one demo, every head at once, on the (T, h · hd) layout of the layers'
/// projections (row stride `ld`): the products q_c k_tc run along the row (vector code over
/// c = head · hd + j), the scores are the sums over each head's hd lanes, and the weighted sum of
/// the values runs along the row again. s: T · dim, w: h · T scratch.
__attribute__((target_clones("avx2", "default"))) void attend_row(
    const float* __restrict q, const float* __restrict k, const float* __restrict v, int64_t ld,
    const float* __restrict bias, int64_t T, int64_t heads, int64_t hd, float* __restrict s,
    float* __restrict w, float* __restrict out) {
  const int64_t dim = heads * hd;
  for (int64_t t = 0; t < T; ++t)
    for (int64_t c = 0; c < dim; ++c) s[t * dim + c] = q[c] * k[t * ld + c];
  for (int64_t h = 0; h < heads; ++h)
    for (int64_t t = 0; t < T; ++t) {
      float sum = 0;
      for (int64_t j = 0; j < hd; ++j) sum += s[t * dim + h * hd + j];
      w[h * T + t] = sum;
    }
  softmax_rows(w, bias, heads, T);
  for (int64_t c = 0; c < dim; ++c) out[c] = 0;
  for (int64_t t = 0; t < T; ++t) {
    float* __restrict e = s;  // the weights spread over their heads' lanes: e_c = w[c / hd][t]
    for (int64_t h = 0; h < heads; ++h)
      for (int64_t j = 0; j < hd; ++j) e[h * hd + j] = w[h * T + t];
    for (int64_t c = 0; c < dim; ++c) out[c] += e[c] * v[t * ld + c];
  }
}

#pragma GCC pop_options

// Groups per parallel task: enough work per task that the pool's overhead stays small.
constexpr int64_t kGrain = 8;

/// For every group g: w_g = softmax(q_g k_gᵀ + bias_g), out_g = w_g v_g, one group at a time so
/// that its scores stay in cache from the first product to the second. q (..., n, d), k and v
/// (..., T, d) with equal leading sizes (views, possibly stride 0); bias (G, T) contiguous. out
/// is laid out like q; w is (..., n, T).
std::pair<torch::Tensor, torch::Tensor> attend_forward(const torch::Tensor& q,
                                                       const torch::Tensor& k,
                                                       const torch::Tensor& v,
                                                       const torch::Tensor& bias) {
  const int64_t n = q.size(-2), d = q.size(-1), T = k.size(-2);
  std::vector<int64_t> w_shape(q.sizes().begin(), q.sizes().end());
  w_shape.back() = T;
  torch::Tensor out = torch::empty_like(q), w = torch::empty(w_shape, q.options());
  const Groups gq = groups_of(q), gk = groups_of(k), gv = groups_of(v), go = groups_of(out);
  const int64_t G = static_cast<int64_t>(gq.offset.size());
  add_flops(FlopKind::kAttention, 4.0 * static_cast<double>(G * n * T * d));  // q kᵀ, w v
  const float *qp = q.data_ptr<float>(), *kp = k.data_ptr<float>(), *vp = v.data_ptr<float>();
  const float* bp = bias.data_ptr<float>();
  float *op = out.data_ptr<float>(), *wp = w.data_ptr<float>();
  at::parallel_for(0, G, kGrain, [&](int64_t begin, int64_t end) {
    for (int64_t g = begin; g < end; ++g) {
      const size_t i = static_cast<size_t>(g);
      float* wg = wp + g * n * T;
      gemm(false, true, n, T, d, qp + gq.offset[i], gq.row_stride, kp + gk.offset[i], gk.row_stride,
           wg, T);  // q kᵀ
      softmax_rows(wg, bp + g * T, n, T);
      gemm(false, false, n, d, T, wg, T, vp + gv.offset[i], gv.row_stride, op + go.offset[i],
           go.row_stride);  // w v
    }
  });
  return {out, w};
}

class Attend : public torch::autograd::Function<Attend> {
 public:
  // As attend_forward; returns {out, weights}.
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& q, const torch::Tensor& k,
                               const torch::Tensor& v, const torch::Tensor& bias) {
    auto [out, w] = attend_forward(q, k, v, bias);
    ctx->save_for_backward({q, k, v, w});
    ctx->mark_non_differentiable({w});
    // No zero gradient materialised for the weights (no gradient flows through them): at the
    // paper's sizes that was a 19-40 MB fill per layer, a third of an update.
    ctx->set_materialize_grads(false);
    return {out, w};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &q = saved[0], &k = saved[1], &v = saved[2], &w = saved[3];
    const int64_t n = q.size(-2), d = q.size(-1), T = k.size(-2);
    if (!grads[0].defined())
      return {torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor()};
    const torch::Tensor dout = dense_rows(grads[0]);
    // Gradients of the (possibly broadcast) key and value views: one dense block per group; the
    // expand's own backward sums the groups that shared a tensor.
    std::vector<int64_t> kv_shape(k.sizes().begin(), k.sizes().end());
    torch::Tensor dq = torch::empty_like(q), dk = torch::empty(kv_shape, k.options()),
                  dv = torch::empty(kv_shape, v.options());
    const Groups gq = groups_of(q), gk = groups_of(k), gv = groups_of(v), gdo = groups_of(dout),
                 gdq = groups_of(dq);
    const int64_t G = static_cast<int64_t>(gq.offset.size());
    add_flops(FlopKind::kAttention, 8.0 * static_cast<double>(G * n * T * d));  // 4 products
    const float *qp = q.data_ptr<float>(), *kp = k.data_ptr<float>(), *vp = v.data_ptr<float>(),
                *wp = w.data_ptr<float>(), *dop = dout.data_ptr<float>();
    float *dqp = dq.data_ptr<float>(), *dkp = dk.data_ptr<float>(), *dvp = dv.data_ptr<float>();
    at::parallel_for(0, G, kGrain, [&](int64_t begin, int64_t end) {
      std::vector<float> ds(static_cast<size_t>(n * T));
      for (int64_t g = begin; g < end; ++g) {
        const size_t i = static_cast<size_t>(g);
        const float* wg = wp + g * n * T;
        const float* dog = dop + gdo.offset[i];
        gemm(false, true, n, T, d, dog, gdo.row_stride, vp + gv.offset[i], gv.row_stride, ds.data(),
             T);  // d w = d out · vᵀ
        softmax_backward_rows(ds.data(), wg, n, T);
        gemm(false, false, n, d, T, ds.data(), T, kp + gk.offset[i], gk.row_stride,
             dqp + gdq.offset[i], gdq.row_stride);  // ds · k
        gemm(true, false, T, d, n, ds.data(), T, qp + gq.offset[i], gq.row_stride, dkp + g * T * d,
             d);                                                                     // dsᵀ q
        gemm(true, false, T, d, n, wg, T, dog, gdo.row_stride, dvp + g * T * d, d);  // wᵀ dout
      }
    });
    return {dq, dk, dv, torch::Tensor()};
  }
};

}  // namespace

torch::Tensor attend(const torch::Tensor& q, const torch::Tensor& keys, const torch::Tensor& values,
                     const torch::Tensor& bias, torch::Tensor* weights) {
  if (q.dim() < 2 || keys.dim() < 2 || values.dim() < 2 || bias.dim() < 1)
    throw std::invalid_argument("attend: q, keys and values need at least 2 dimensions");
  if (q.scalar_type() != torch::kFloat || keys.scalar_type() != torch::kFloat ||
      values.scalar_type() != torch::kFloat || bias.scalar_type() != torch::kFloat)
    throw std::invalid_argument("attend: float32 tensors only");
  const int64_t n = q.size(-2), d = q.size(-1), T = keys.size(-2);
  if (keys.size(-1) != d || values.size(-1) != d || values.size(-2) != T || bias.size(-1) != T ||
      (bias.dim() >= 2 && bias.size(-2) != 1))
    throw std::invalid_argument(
        "attend: q (..., n, d), keys and values (..., T, d) and bias "
        "(..., 1, T) do not fit");
  std::vector<int64_t> lead(q.sizes().begin(), q.sizes().end() - 2);
  lead = at::infer_size(lead, keys.sizes().slice(0, keys.dim() - 2));
  lead = at::infer_size(lead, values.sizes().slice(0, values.dim() - 2));
  if (bias.dim() > 2) lead = at::infer_size(lead, bias.sizes().slice(0, bias.dim() - 2));
  const auto shaped = [&](const torch::Tensor& t, int64_t rows) {
    std::vector<int64_t> s = lead;
    s.push_back(rows);
    s.push_back(t.size(-1));
    return dense_rows(t.expand(s));
  };
  std::vector<int64_t> bias_shape = lead;
  bias_shape.push_back(1);
  bias_shape.push_back(T);
  const torch::Tensor bias_rows =
      (bias.dim() >= 2 ? bias : bias.view({1, T})).expand(bias_shape).contiguous().detach();
  // Empty products, and a single query row (acting, one state at a time): torch's own operators.
  // For one row the groups' products are a few dozen multiply-adds each and this loop's fixed
  // costs are larger than bmm's (BM_AttentionKernel/2 against BM_AttentionTorch/2).
  if (n <= 1 || T == 0 || d == 0) {
    const torch::Tensor w = torch::softmax(torch::matmul(q, keys.transpose(-2, -1)) + bias, -1);
    if (weights) *weights = w.detach();
    return torch::matmul(w, values);
  }
  const torch::Tensor qs = shaped(q, n), ks = shaped(keys, T), vs = shaped(values, T);
  if (!torch::GradMode::is_enabled() ||
      !(q.requires_grad() || keys.requires_grad() || values.requires_grad())) {
    auto [out, w] = attend_forward(qs, ks, vs, bias_rows);  // no gradient: no autograd record
    if (weights) *weights = w;
    return out;
  }
  variable_list out = Attend::apply(qs, ks, vs, bias_rows);
  if (weights) *weights = out[1];
  return out[0];
}

void attend_rows(const float* q, int64_t rows, const int64_t* demo, const torch::Tensor& keys,
                 const torch::Tensor& values, const torch::Tensor& bias, float* out) {
  if (keys.dim() != 4 || values.sizes() != keys.sizes() || keys.scalar_type() != torch::kFloat ||
      values.scalar_type() != torch::kFloat || bias.scalar_type() != torch::kFloat ||
      bias.numel() != keys.size(0) * keys.size(2))
    throw std::invalid_argument(
        "attend_rows: keys and values (D, h, T, hd) float32 and bias (D, 1, 1, T) do not fit");
  const int64_t D = keys.size(0), heads = keys.size(1), T = keys.size(2), hd = keys.size(3);
  const int64_t dim = heads * hd;
  // The projections' layout, (D, T, h, hd) in memory seen as (D, h, T, hd); else a copy in it.
  const auto laid_out = [&](const torch::Tensor& t) {
    const bool projected =
        t.stride(3) == 1 && t.stride(1) == hd && t.stride(2) == dim && t.stride(0) == T * dim;
    return projected ? t : t.transpose(1, 2).contiguous().transpose(1, 2);
  };
  const torch::Tensor k = laid_out(keys), v = laid_out(values), b = bias.contiguous();
  const float *kp = k.data_ptr<float>(), *vp = v.data_ptr<float>(), *bp = b.data_ptr<float>();
  std::vector<float> s(static_cast<size_t>(std::max<int64_t>(1, T * dim))),
      w(static_cast<size_t>(std::max<int64_t>(1, heads * T)));
  for (int64_t i = 0; i < rows; ++i) {
    const int64_t d = demo[i];
    if (d < 0 || d >= D) throw std::invalid_argument("attend_rows: a row's demo is out of range");
    attend_row(q + i * dim, kp + d * T * dim, vp + d * T * dim, dim, bp + d * T, T, heads, hd,
               s.data(), w.data(), out + i * dim);
  }
  add_flops(FlopKind::kAttention, 4.0 * static_cast<double>(rows * T * dim));
}

}  // namespace itorl::models
