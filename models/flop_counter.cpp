#include "models/flop_counter.h"

#include <ATen/record_function.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>

namespace itorl::models {
namespace {

thread_local FlopCounter* current = nullptr;

enum class Product { kNone, kMm, kAddmm, kBmm, kBaddbmm, kAddbmm };

Product product_of(const char* name) {
  if (std::strncmp(name, "aten::", 6) != 0) return Product::kNone;
  const char* op = name + 6;
  // In-place and out= variants count as their operator ("addmm_", "bmm.out" is not a name:
  // the overload is not part of it).
  const auto is = [&](const char* base) {
    const size_t n = std::strlen(base);
    return std::strncmp(op, base, n) == 0 && (op[n] == '\0' || (op[n] == '_' && op[n + 1] == '\0'));
  };
  if (is("mm")) return Product::kMm;
  if (is("addmm")) return Product::kAddmm;
  if (is("bmm")) return Product::kBmm;
  if (is("baddbmm")) return Product::kBaddbmm;
  if (is("addbmm")) return Product::kAddbmm;
  return Product::kNone;
}

double numel_of(const c10::IValue& v) {
  return v.isTensor() ? static_cast<double>(v.toTensor().numel()) : 0.0;
}

// 2·M·N·K of a product from its operands (the two matrices are the last two tensor inputs).
double product_flops(Product p, c10::ArrayRef<const c10::IValue> in) {
  const size_t a = (p == Product::kMm || p == Product::kBmm) ? 0 : 1;
  if (in.size() < a + 2 || !in[a].isTensor() || !in[a + 1].isTensor()) return 0;
  const at::Tensor &x = in[a].toTensor(), &y = in[a + 1].toTensor();
  if (x.dim() < 2 || y.dim() < 2) return 0;
  // x (..., M, K), y (..., K, N): 2 · batch · M · K · N.
  return 2.0 * static_cast<double>(x.numel()) * static_cast<double>(y.size(-1));
}

}  // namespace

const char* flop_kind_name(FlopKind kind) {
  switch (kind) {
    case FlopKind::kLinear:
      return "linear";
    case FlopKind::kAttention:
      return "attention";
    case FlopKind::kLayerNorm:
      return "layer norm";
  }
  return "?";
}

FlopCount& FlopCount::operator+=(const FlopCount& o) {
  for (int i = 0; i < kFlopKinds; ++i)
    flops[static_cast<size_t>(i)] += o.flops[static_cast<size_t>(i)];
  operators += o.operators;
  return *this;
}

std::string FlopCount::describe() const {
  char text[160];
  std::snprintf(text, sizeof text, "%.3f GFLOP (linear %.3f, attention %.3f, layer norm %.3f)",
                total() / 1e9, flops[0] / 1e9, flops[1] / 1e9, flops[2] / 1e9);
  return text;
}

struct FlopCallbacks {
  static std::unique_ptr<at::ObserverContext> start(const at::RecordFunction& fn) {
    FlopCounter* c = current;
    if (!c) return nullptr;
    ++c->count_.operators;
    const char* name = fn.name();
    const Product p = product_of(name);
    if (p != Product::kNone) {
      if (c->product_depth_++ == 0)
        c->count_.flops[static_cast<size_t>(FlopKind::kLinear)] += product_flops(p, fn.inputs());
      return nullptr;
    }
    if (c->product_depth_ > 0) return nullptr;
    if (std::strcmp(name, "aten::native_layer_norm") == 0 && !fn.inputs().empty())
      c->count_.flops[static_cast<size_t>(FlopKind::kLayerNorm)] += 5 * numel_of(fn.inputs()[0]);
    else if (std::strcmp(name, "aten::native_layer_norm_backward") == 0 && !fn.inputs().empty())
      c->count_.flops[static_cast<size_t>(FlopKind::kLayerNorm)] += 8 * numel_of(fn.inputs()[0]);
    return nullptr;
  }
  static void end(const at::RecordFunction& fn, at::ObserverContext*) {
    FlopCounter* c = current;
    if (c && product_of(fn.name()) != Product::kNone)
      c->product_depth_ = std::max(0, c->product_depth_ - 1);
  }
};

FlopCounter::FlopCounter() : outer_(current) {
  current = this;
  if (outer_) return;  // the outermost counter's callback serves the inner ones
  handle_ = at::addThreadLocalCallback(
      at::RecordFunctionCallback(&FlopCallbacks::start, &FlopCallbacks::end)
          .needsInputs(true)
          .scopes({at::RecordScope::FUNCTION, at::RecordScope::BACKWARD_FUNCTION}));
}

FlopCounter::~FlopCounter() {
  if (!outer_) at::removeCallback(handle_);
  current = outer_;
  if (outer_) outer_->count_ += count_;
}

void add_flops(FlopKind kind, double flops) {
  if (current) current->count_.flops[static_cast<size_t>(kind)] += flops;
}

double sgemm_peak_gflops(int repeats) {
  torch::NoGradGuard no_grad;
  constexpr int64_t n = 1024;
  const torch::Tensor a = torch::rand({n, n}), b = torch::rand({n, n});
  torch::Tensor c = torch::empty({n, n});
  torch::mm_out(c, a, b);  // warm-up: the BLAS's buffers and threads
  double best = 1e30;
  for (int i = 0; i < std::max(1, repeats); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    torch::mm_out(c, a, b);
    best = std::min(best,
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return 2.0 * n * n * n / best / 1e9;
}

}  // namespace itorl::models
