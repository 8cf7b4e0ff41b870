#include "models/networks.h"

#include <cmath>

namespace itorl::models {

DemoContext DemoContext::detached() const {
  DemoContext c;
  for (const auto& k : keys) c.keys.push_back(k.detach());
  for (const auto& v : values) c.values.push_back(v.detach());
  c.padding = padding;
  c.bias = bias;
  if (task.defined()) c.task = task.detach();
  for (const auto& e : extra) c.extra.push_back(e.defined() ? e.detach() : e);
  return c;
}

bool ActionBounds::unit() const {
  if (low.size() != high.size()) return false;
  for (size_t i = 0; i < low.size(); ++i)
    if (low[i] != -1.0f || high[i] != 1.0f) return false;
  return true;
}

torch::Tensor squash(const torch::Tensor& u, const ActionBounds& bounds) {
  const torch::Tensor t = torch::tanh(u);
  if (bounds.unit()) return t;
  const auto A = static_cast<int64_t>(bounds.low.size());
  if (bounds.high.size() != bounds.low.size() || u.size(-1) != A)
    throw std::invalid_argument("action bounds have " + std::to_string(A) +
                                " dimensions, the policy " + std::to_string(u.size(-1)));
  std::vector<float> centre(bounds.low.size()), half(bounds.low.size());
  for (size_t i = 0; i < centre.size(); ++i) {
    centre[i] = (bounds.high[i] + bounds.low[i]) / 2;
    half[i] = (bounds.high[i] - bounds.low[i]) / 2;
  }
  return torch::tensor(centre) + torch::tensor(half) * t;
}

Sample sample_policy(const PolicyOutput& policy, bool deterministic, const ActionBounds& bounds) {
  const torch::Tensor std = policy.log_std.exp();
  const torch::Tensor noise =
      deterministic ? torch::zeros_like(policy.mean) : torch::randn_like(policy.mean);
  const torch::Tensor u = policy.mean + std * noise;
  const torch::Tensor action = squash(u, bounds);
  // log N(u; mean, std) - Σ log(1 - tanh(u)²), the latter in the stable form 2(log 2 - u -
  // softplus(-2u)).
  const torch::Tensor gaussian =
      (-0.5 * noise.pow(2) - policy.log_std - 0.5 * std::log(2 * M_PI)).sum(-1);
  const torch::Tensor correction =
      (2.0 * (std::log(2.0) - u - torch::nn::functional::softplus(-2.0 * u))).sum(-1);
  return {action, gaussian - correction};
}

int64_t parameter_count(const torch::nn::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

}  // namespace itorl::models
