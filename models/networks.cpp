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

ActionBounds::ActionBounds(const std::vector<float>& low, const std::vector<float>& high) {
  if (low.size() != high.size())
    throw std::invalid_argument("action bounds: low and high differ in length");
  bool unit = true;
  std::vector<float> centre(low.size()), half(low.size());
  for (size_t i = 0; i < low.size(); ++i) {
    if (!(low[i] < high[i])) throw std::invalid_argument("action bounds: low must be < high");
    unit = unit && low[i] == -1.0f && high[i] == 1.0f;
    centre[i] = (high[i] + low[i]) / 2;
    half[i] = (high[i] - low[i]) / 2;
  }
  if (unit) return;  // tanh itself
  centre_ = torch::tensor(centre);
  half_ = torch::tensor(half);
}

torch::Tensor squash(const torch::Tensor& u, const ActionBounds& bounds) {
  const torch::Tensor t = torch::tanh(u);
  if (bounds.unit()) return t;
  if (u.size(-1) != bounds.dims())
    throw std::invalid_argument("action bounds have " + std::to_string(bounds.dims()) +
                                " dimensions, the policy " + std::to_string(u.size(-1)));
  return bounds.centre() + bounds.half() * t;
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
