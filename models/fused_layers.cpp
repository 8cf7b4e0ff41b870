#include "models/fused_layers.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "models/blas.h"
#include "models/flop_counter.h"

namespace itorl::models::fused {
namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

constexpr float kSlope = 0.01f;  // F::leaky_relu's default
constexpr float kEps = 1e-5f;    // torch::nn::LayerNorm's default

void check_float(const torch::Tensor& t, const char* what) {
  if (!t.defined() || t.scalar_type() != torch::kFloat || !t.device().is_cpu())
    throw std::invalid_argument(std::string("fused: ") + what + " must be a float32 CPU tensor");
}

// A per-member vector (a bias, a layer norm's γ or β): n values for each of the E members.
void check_vector(const torch::Tensor& t, int64_t E, int64_t n, const char* what) {
  check_float(t, what);
  if (t.numel() != E * n)
    throw std::invalid_argument(std::string("fused: ") + what + " has " +
                                std::to_string(t.numel()) + " values, expected " +
                                std::to_string(E) + " × " + std::to_string(n));
}

// Members, rows and features of one call: weight (out, in) is one member, (E, out, in) E.
struct Shape {
  int64_t E = 1, R = 0, in = 0, out = 0;
};

Shape shape_of(const torch::Tensor& x, const torch::Tensor& w, bool shared) {
  Shape s;
  s.E = w.dim() == 3 ? w.size(0) : 1;
  s.out = w.size(-2);
  s.in = w.size(-1);
  if (x.size(-1) != s.in)
    throw std::invalid_argument("fused: the input has " + std::to_string(x.size(-1)) +
                                " features, the layer takes " + std::to_string(s.in));
  s.R = x.numel() / std::max<int64_t>(1, s.in);
  if (w.dim() == 3 && !shared) {
    if (x.dim() < 2 || x.size(0) != s.E)
      throw std::invalid_argument("fused: an ensemble's input needs its members first");
    s.R /= s.E;
  }
  return s;
}

// The element-wise passes below are compiled without trapping math (it changes no result and lets
// GCC turn the selects into vector blends) and twice, for AVX2 and for any x86-64 (target_clones,
// picked at load time), as the attention kernel's softmax is. Reductions over a row run in
// kLanes partial sums so that they vectorise too.
#pragma GCC push_options
#pragma GCC optimize("no-trapping-math")
#define ITORL_VECTOR __attribute__((target_clones("avx2", "default")))

constexpr int64_t kLanes = 8;

// The product's epilogue, one pass: every row of y (rows × n, dense) ← act(y + scale · b).
ITORL_VECTOR void bias_act_rows(float* __restrict y, const float* __restrict b, int64_t rows,
                                int64_t n, float scale, bool leaky) {
  if (leaky) {
    for (int64_t r = 0; r < rows; ++r)
      for (int64_t j = 0; j < n; ++j) {
        const float v = y[r * n + j] + scale * b[j];
        y[r * n + j] = v > 0 ? v : kSlope * v;
      }
  } else {
    for (int64_t r = 0; r < rows; ++r)
      for (int64_t j = 0; j < n; ++j) y[r * n + j] += scale * b[j];
  }
}

// db (n) = scale · Σ_r dz[r] (rows × n).
ITORL_VECTOR void sum_rows(const float* __restrict dz, float* __restrict db, int64_t rows,
                           int64_t n, float scale) {
  for (int64_t j = 0; j < n; ++j) db[j] = 0;
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t j = 0; j < n; ++j) db[j] += dz[r * n + j];
  for (int64_t j = 0; j < n; ++j) db[j] *= scale;
}

// out = d · LeakyReLU'(the pre-activation), read from the output's sign (slope > 0 keeps it).
ITORL_VECTOR void leaky_backward(float* __restrict out, const float* __restrict d,
                                 const float* __restrict y, int64_t n) {
  for (int64_t i = 0; i < n; ++i) out[i] = y[i] > 0 ? d[i] : kSlope * d[i];
}

ITORL_VECTOR void multiply(float* __restrict out, const float* __restrict a,
                           const float* __restrict b, int64_t n) {
  for (int64_t i = 0; i < n; ++i) out[i] = a[i] * b[i];
}

// Σ of a row (n) in kLanes partial sums.
inline float row_sum(const float* __restrict v, int64_t n) {
  const int64_t body = n / kLanes * kLanes;
  float part[kLanes] = {};
  for (int64_t j = 0; j < body; j += kLanes)
    for (int64_t l = 0; l < kLanes; ++l) part[l] += v[j + l];
  float total = 0;
  for (int64_t j = body; j < n; ++j) total += v[j];
  for (int64_t l = 0; l < kLanes; ++l) total += part[l];
  return total;
}

// Row by row: u ← x + (u + b) · mask (mask null: none), then u ← x̂ = (u − mean) · rstd (in
// place), y = x̂ · γ + β; rstd per row.
ITORL_VECTOR void add_norm_rows(float* __restrict u, const float* __restrict x,
                                const float* __restrict b, const float* __restrict mask,
                                const float* __restrict gamma, const float* __restrict beta,
                                float* __restrict y, float* __restrict rstd, int64_t rows,
                                int64_t dim) {
  std::vector<float> centred(static_cast<size_t>(dim));
  float* __restrict c = centred.data();
  for (int64_t r = 0; r < rows; ++r) {
    float* __restrict row = u + r * dim;
    const float* __restrict xr = x + r * dim;
    if (mask) {
      const float* __restrict mr = mask + r * dim;
      for (int64_t j = 0; j < dim; ++j) row[j] = xr[j] + (row[j] + b[j]) * mr[j];
    } else {
      for (int64_t j = 0; j < dim; ++j) row[j] = xr[j] + (row[j] + b[j]);
    }
    const float mean = row_sum(row, dim) / static_cast<float>(dim);
    for (int64_t j = 0; j < dim; ++j) {
      const float v = row[j] - mean;
      c[j] = v * v;
    }
    const float inv = 1.0f / std::sqrt(row_sum(c, dim) / static_cast<float>(dim) + kEps);
    rstd[r] = inv;
    float* __restrict yr = y + r * dim;
    for (int64_t j = 0; j < dim; ++j) {
      row[j] = (row[j] - mean) * inv;
      yr[j] = row[j] * gamma[j] + beta[j];
    }
  }
}

// The layer norm's backward, row by row: dγ += dy · x̂, dβ += dy, and
// dr = rstd · (dx̂ − mean(dx̂) − x̂ · mean(dx̂ · x̂)) with dx̂ = dy · γ.
ITORL_VECTOR void norm_backward_rows(const float* __restrict dy, const float* __restrict xhat,
                                     const float* __restrict rstd, const float* __restrict gamma,
                                     float* __restrict dgamma, float* __restrict dbeta,
                                     float* __restrict dr, int64_t rows, int64_t dim) {
  std::vector<float> buffer(static_cast<size_t>(2 * dim));
  float* __restrict d = buffer.data();
  float* __restrict dx = buffer.data() + dim;
  for (int64_t r = 0; r < rows; ++r) {
    const float* __restrict dyr = dy + r * dim;
    const float* __restrict xr = xhat + r * dim;
    for (int64_t j = 0; j < dim; ++j) {
      dgamma[j] += dyr[j] * xr[j];
      dbeta[j] += dyr[j];
      d[j] = dyr[j] * gamma[j];
      dx[j] = d[j] * xr[j];
    }
    const float mean_d = row_sum(d, dim) / static_cast<float>(dim);
    const float mean_dx = row_sum(dx, dim) / static_cast<float>(dim);
    const float inv = rstd[r];
    float* __restrict out = dr + r * dim;
    for (int64_t j = 0; j < dim; ++j) out[j] = inv * (d[j] - mean_d - xr[j] * mean_dx);
  }
}

#undef ITORL_VECTOR
#pragma GCC pop_options

// ---- linear ---------------------------------------------------------------------------------

// x: (..., in) [one member, or shared by every member] or (E, ..., in), contiguous; weight
// (out, in) or (E, out, in); bias (out) or (E, out). Returns y (..., out) or (E, ..., out): the
// shapes are the caller's, so that no view adds a node to the graph.
class LinearFn : public torch::autograd::Function<LinearFn> {
 public:
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& w,
                               const torch::Tensor& b, bool leaky, double scale, bool shared) {
    const Shape s = shape_of(x, w, shared);
    const float a = static_cast<float>(scale);
    std::vector<int64_t> shape = x.sizes().vec();
    shape.back() = s.out;
    if (shared && w.dim() == 3) shape.insert(shape.begin(), s.E);
    torch::Tensor y = torch::empty(shape);
    const float *xp = x.data_ptr<float>(), *wp = w.data_ptr<float>(), *bp = b.data_ptr<float>();
    float* yp = y.data_ptr<float>();
    const int64_t x_member = w.dim() == 3 && !shared ? s.R * s.in : 0;
    for (int64_t e = 0; e < s.E; ++e) {
      float* ye = yp + e * s.R * s.out;
      blas::gemm(false, true, s.R, s.out, s.in, a, xp + e * x_member, s.in, wp + e * s.out * s.in,
                 s.in, 0.0f, ye, s.out);
      bias_act_rows(ye, bp + e * s.out, s.R, s.out, a, leaky);
    }
    add_flops(FlopKind::kLinear, 2.0 * static_cast<double>(s.E * s.R * s.in * s.out));
    ctx->saved_data["leaky"] = leaky;
    ctx->saved_data["scale"] = scale;
    ctx->saved_data["shared"] = shared;
    ctx->save_for_backward({x, w, leaky ? y : torch::Tensor()});
    return {y};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &x = saved[0], &w = saved[1], &y = saved[2];
    const bool leaky = ctx->saved_data["leaky"].toBool();
    const bool shared = ctx->saved_data["shared"].toBool();
    const float a = static_cast<float>(ctx->saved_data["scale"].toDouble());
    const Shape s = shape_of(x, w, shared);
    torch::Tensor dz = grads[0].contiguous();
    if (leaky) {
      const torch::Tensor dy = dz;
      dz = torch::empty_like(dy);
      leaky_backward(dz.data_ptr<float>(), dy.data_ptr<float>(), y.data_ptr<float>(), dz.numel());
    }
    const float *dzp = dz.data_ptr<float>(), *xp = x.data_ptr<float>(), *wp = w.data_ptr<float>();
    const int64_t x_member = w.dim() == 3 && !shared ? s.R * s.in : 0;
    torch::Tensor dx, dw, db;
    double products = 0;
    if (ctx->needs_input_grad(0)) {
      dx = torch::empty_like(x);
      float* p = dx.data_ptr<float>();
      for (int64_t e = 0; e < s.E; ++e)  // shared: Σ_e dz_e W_e into one buffer
        blas::gemm(false, false, s.R, s.in, s.out, a, dzp + e * s.R * s.out, s.out,
                   wp + e * s.out * s.in, s.in, shared && e > 0 ? 1.0f : 0.0f, p + e * x_member,
                   s.in);
      ++products;
    }
    if (ctx->needs_input_grad(1)) {
      dw = torch::empty_like(w);
      float* p = dw.data_ptr<float>();
      for (int64_t e = 0; e < s.E; ++e)
        blas::gemm(true, false, s.out, s.in, s.R, a, dzp + e * s.R * s.out, s.out,
                   xp + e * x_member, s.in, 0.0f, p + e * s.out * s.in, s.in);
      ++products;
    }
    if (ctx->needs_input_grad(2)) {
      db = w.dim() == 3 ? torch::empty({s.E, s.out}) : torch::empty({s.out});
      for (int64_t e = 0; e < s.E; ++e)
        sum_rows(dzp + e * s.R * s.out, db.data_ptr<float>() + e * s.out, s.R, s.out, a);
    }
    add_flops(FlopKind::kLinear, products * 2.0 * static_cast<double>(s.E * s.R * s.in * s.out));
    return {dx, dw, db, torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

torch::Tensor run_linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b,
                         bool leaky, double scale, bool shared) {
  check_float(x, "the input");
  check_float(w, "the weight");
  const Shape s = shape_of(x, w, shared);  // refuses what does not fit before autograd records
  check_vector(b, s.E, s.out, "the bias");
  return LinearFn::apply(x.contiguous(), w.contiguous(), b.contiguous(), leaky, scale, shared)[0];
}

// ---- residual + layer norm ------------------------------------------------------------------

// x (..., dim) or (E, ..., dim); h (..., in) or (E, ..., in), both contiguous; weight (dim, in)
// or (E, dim, in); bias,
// gamma, beta (dim) or (E, dim); mask: no elements (no dropout), or the dropout's scaled keep
// mask of y's shape (autograd takes no undefined tensor as an input).
class ResidualNormFn : public torch::autograd::Function<ResidualNormFn> {
 public:
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& h,
                               const torch::Tensor& w, const torch::Tensor& b,
                               const torch::Tensor& gamma, const torch::Tensor& beta,
                               const torch::Tensor& mask) {
    const Shape s = shape_of(h, w, false);
    const int64_t dim = s.out;
    torch::Tensor y = torch::empty_like(x), xhat = torch::empty_like(x);
    torch::Tensor rstd = torch::empty({s.E * s.R});
    const float *xp = x.data_ptr<float>(), *hp = h.data_ptr<float>(), *wp = w.data_ptr<float>(),
                *bp = b.data_ptr<float>(), *gp = gamma.data_ptr<float>(),
                *betap = beta.data_ptr<float>();
    const float* mp = mask.numel() ? mask.data_ptr<float>() : nullptr;
    float *yp = y.data_ptr<float>(), *xh = xhat.data_ptr<float>(), *rp = rstd.data_ptr<float>();
    for (int64_t e = 0; e < s.E; ++e) {
      float* u = xh + e * s.R * dim;  // the product, then the residual, then x̂, in place
      blas::gemm(false, true, s.R, dim, s.in, 1.0f, hp + e * s.R * s.in, s.in, wp + e * dim * s.in,
                 s.in, 0.0f, u, dim);
      add_norm_rows(u, xp + e * s.R * dim, bp + e * dim, mp ? mp + e * s.R * dim : nullptr,
                    gp + e * dim, betap + e * dim, yp + e * s.R * dim, rp + e * s.R, s.R, dim);
    }
    add_flops(FlopKind::kLinear, 2.0 * static_cast<double>(s.E * s.R * s.in * dim));
    add_flops(FlopKind::kLayerNorm, 5.0 * static_cast<double>(s.E * s.R * dim));
    ctx->save_for_backward({h, w, gamma, mask, xhat, rstd});
    return {y};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &h = saved[0], &w = saved[1], &gamma = saved[2], &mask = saved[3],
                        &xhat = saved[4], &rstd = saved[5];
    const Shape s = shape_of(h, w, false);
    const int64_t dim = s.out;
    const torch::Tensor dy = grads[0].contiguous();
    torch::Tensor dr = torch::empty_like(xhat);  // d(residual) = d x
    torch::Tensor dgamma = torch::zeros_like(gamma), dbeta = torch::zeros_like(gamma);
    const float *dyp = dy.data_ptr<float>(), *xh = xhat.data_ptr<float>(),
                *rp = rstd.data_ptr<float>(), *gp = gamma.data_ptr<float>();
    const float* mp = mask.numel() ? mask.data_ptr<float>() : nullptr;
    float *drp = dr.data_ptr<float>(), *dgp = dgamma.data_ptr<float>(),
          *dbp = dbeta.data_ptr<float>();
    for (int64_t e = 0; e < s.E; ++e)
      norm_backward_rows(dyp + e * s.R * dim, xh + e * s.R * dim, rp + e * s.R, gp + e * dim,
                         dgp + e * dim, dbp + e * dim, drp + e * s.R * dim, s.R, dim);
    // Through the dropout to the product: du = dr · mask.
    torch::Tensor du = dr;
    if (mp) {
      du = torch::empty_like(dr);
      multiply(du.data_ptr<float>(), drp, mp, du.numel());
    }
    const float *dup = du.data_ptr<float>(), *hp = h.data_ptr<float>(), *wp = w.data_ptr<float>();
    torch::Tensor dh, dw, db;
    double products = 0;
    if (ctx->needs_input_grad(1)) {
      dh = torch::empty_like(h);
      for (int64_t e = 0; e < s.E; ++e)
        blas::gemm(false, false, s.R, s.in, dim, 1.0f, dup + e * s.R * dim, dim,
                   wp + e * dim * s.in, s.in, 0.0f, dh.data_ptr<float>() + e * s.R * s.in, s.in);
      ++products;
    }
    if (ctx->needs_input_grad(2)) {
      dw = torch::empty_like(w);
      for (int64_t e = 0; e < s.E; ++e)
        blas::gemm(true, false, dim, s.in, s.R, 1.0f, dup + e * s.R * dim, dim, hp + e * s.R * s.in,
                   s.in, 0.0f, dw.data_ptr<float>() + e * dim * s.in, s.in);
      ++products;
    }
    if (ctx->needs_input_grad(3)) {
      db = torch::empty_like(gamma);
      for (int64_t e = 0; e < s.E; ++e)
        sum_rows(dup + e * s.R * dim, db.data_ptr<float>() + e * dim, s.R, dim, 1.0f);
    }
    add_flops(FlopKind::kLinear, products * 2.0 * static_cast<double>(s.E * s.R * s.in * dim));
    add_flops(FlopKind::kLayerNorm, 8.0 * static_cast<double>(s.E * s.R * dim));
    return {ctx->needs_input_grad(0) ? dr : torch::Tensor(),
            dh,
            dw,
            db,
            ctx->needs_input_grad(4) ? dgamma : torch::Tensor(),
            ctx->needs_input_grad(5) ? dbeta : torch::Tensor(),
            torch::Tensor()};
  }
};

}  // namespace

torch::Tensor linear(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias,
                     bool leaky, double scale) {
  // An ensemble's input broadcast over the members: read once per member.
  if (weight.dim() == 3 && x.dim() >= 2 && x.size(0) == weight.size(0) && x.size(0) > 1 &&
      x.stride(0) == 0)
    return run_linear(x.select(0, 0), weight, bias, leaky, scale, true);
  return run_linear(x, weight, bias, leaky, scale, false);
}

torch::Tensor linear_shared(const torch::Tensor& x, const torch::Tensor& weight,
                            const torch::Tensor& bias, bool leaky) {
  if (weight.dim() != 3)
    throw std::invalid_argument("fused::linear_shared: the weight is not an ensemble's");
  return run_linear(x, weight, bias, leaky, 1.0, true);
}

torch::Tensor residual_norm(const torch::Tensor& x, const torch::Tensor& h,
                            const torch::Tensor& weight, const torch::Tensor& bias,
                            const torch::Tensor& gamma, const torch::Tensor& beta, double dropout,
                            bool training) {
  check_float(x, "the residual");
  check_float(h, "the input");
  check_float(weight, "the weight");
  const Shape s = shape_of(h, weight, false);
  if (x.size(-1) != s.out || x.numel() != s.E * s.R * s.out)
    throw std::invalid_argument("fused::residual_norm: the residual's shape does not fit");
  check_vector(bias, s.E, s.out, "the bias");
  check_vector(gamma, s.E, s.out, "the layer norm's weight");
  check_vector(beta, s.E, s.out, "the layer norm's bias");
  torch::Tensor mask = torch::empty({0});
  if (training && dropout >= 1) {
    mask = torch::zeros({s.E * s.R * s.out});  // as at::dropout: every unit dropped, no draw
  } else if (training && dropout > 0) {
    // As at::dropout: noise = bernoulli_(1 - p) / (1 - p), of the product's shape.
    mask = torch::empty({s.E * s.R * s.out}).bernoulli_(1 - dropout).div_(1 - dropout);
  }
  return ResidualNormFn::apply(x.contiguous(), h.contiguous(), weight.contiguous(),
                               bias.contiguous(), gamma.contiguous(), beta.contiguous(), mask)[0];
}

namespace rows {
namespace {

// One network's parameter as a raw pointer: the layers' own tensors, float32 and dense.
const float* dense(const torch::Tensor& t, int64_t numel, const char* what) {
  check_vector(t, 1, numel, what);
  if (!t.is_contiguous())
    throw std::invalid_argument(std::string("fused::rows: ") + what + " is not dense");
  return t.data_ptr<float>();
}

// y (rows, out) = x (rows, in) Wᵀ, scaled by a.
void product(const float* x, int64_t rows, int64_t in, int64_t out, const float* w, float a,
             float* y) {
  if (rows == 1)
    blas::matvec(out, in, a, w, x, y);
  else
    blas::gemm(false, true, rows, out, in, a, x, in, w, in, 0.0f, y, out);
}

}  // namespace

void linear(const float* x, int64_t rows, const torch::Tensor& weight, const torch::Tensor& bias,
            bool leaky, float scale, float* y) {
  if (weight.dim() != 2) throw std::invalid_argument("fused::rows::linear: one network only");
  const int64_t out = weight.size(0), in = weight.size(1);
  const float* w = dense(weight, out * in, "the weight");
  const float* b = dense(bias, out, "the bias");
  product(x, rows, in, out, w, scale, y);
  bias_act_rows(y, b, rows, out, scale, leaky);
  add_flops(FlopKind::kLinear, 2.0 * static_cast<double>(rows * in * out));
}

void residual_norm(const float* x, const float* h, int64_t rows, const torch::Tensor& weight,
                   const torch::Tensor& bias, const torch::Tensor& gamma, const torch::Tensor& beta,
                   float* scratch, float* y) {
  if (weight.dim() != 2)
    throw std::invalid_argument("fused::rows::residual_norm: one network only");
  const int64_t dim = weight.size(0), in = weight.size(1);
  const float* w = dense(weight, dim * in, "the weight");
  const float* b = dense(bias, dim, "the bias");
  const float* g = dense(gamma, dim, "the layer norm's weight");
  const float* be = dense(beta, dim, "the layer norm's bias");
  std::vector<float> rstd(static_cast<size_t>(rows));
  product(h, rows, in, dim, w, 1.0f, scratch);
  add_norm_rows(scratch, x, b, nullptr, g, be, y, rstd.data(), rows, dim);
  add_flops(FlopKind::kLinear, 2.0 * static_cast<double>(rows * in * dim));
  add_flops(FlopKind::kLayerNorm, 5.0 * static_cast<double>(rows * dim));
}

}  // namespace rows

}  // namespace itorl::models::fused
