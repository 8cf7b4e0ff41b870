#include "models/networks.h"

#include <cmath>

#include "core/error.h"

namespace itorl::models {

DemoContext DemoContext::detached() const {
  DemoContext c;
  for (const auto& k : keys) c.keys.push_back(k.detach());
  for (const auto& v : values) c.values.push_back(v.detach());
  c.padding = padding;
  c.bias = bias;
  if (task.defined()) c.task = task.detach();
  for (const auto& e : extra) c.extra.push_back(e.defined() ? e.detach() : e);
  for (const auto& m : members) c.members.push_back(m.detached());
  return c;
}

void copy_by_name(const torch::nn::Module& from, torch::nn::Module& to) {
  torch::NoGradGuard no_grad;
  auto copy = [](const auto& src, const auto& dst) {
    for (const auto& d : dst) {
      const torch::Tensor* s = src.find(d.key());
      if (!s)
        throw core::Error("", d.key(),
                          "missing from the network copied from (another architecture?)");
      if (s->sizes() != d.value().sizes())
        throw core::Error("", d.key(),
                          "has shape " + c10::str(s->sizes()) + " in the network copied from, " +
                              c10::str(d.value().sizes()) + " here (another size?)");
      d.value().copy_(*s);
    }
  };
  copy(from.named_parameters(true), to.named_parameters(true));
  copy(from.named_buffers(true), to.named_buffers(true));
}

CriticList::CriticList(std::vector<std::shared_ptr<Critic>> members,
                       std::function<std::shared_ptr<Critic>()> factory)
    : members_(std::move(members)), factory_(std::move(factory)) {
  if (members_.empty()) throw core::Error("", "critic", "an ensemble needs at least one member");
  for (size_t i = 0; i < members_.size(); ++i) register_module(std::to_string(i), members_[i]);
}

DemoContext CriticList::encode(const DemoBatch& demos, const torch::Tensor& policy_actions) {
  DemoContext c;
  for (auto& m : members_) c.members.push_back(m->encode(demos, policy_actions));
  return c;
}

torch::Tensor CriticList::forward(const torch::Tensor& observations, const torch::Tensor& actions,
                                  const DemoContext& context, const DemoBatch& demos) {
  std::vector<torch::Tensor> q;
  for (size_t i = 0; i < members_.size(); ++i)
    q.push_back(members_[i]->forward(observations, actions, context.members.at(i), demos));
  return torch::stack(q);
}

void CriticList::load_member(int64_t i, const Critic& from) {
  copy_by_name(from, *members_.at(static_cast<size_t>(i)));
}

void CriticList::store_member(int64_t i, Critic& to) const {
  copy_by_name(*members_.at(static_cast<size_t>(i)), to);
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
  return sample_policy(
      policy, deterministic ? torch::zeros_like(policy.mean) : torch::randn_like(policy.mean),
      bounds);
}

Sample sample_policy(const PolicyOutput& policy, const torch::Tensor& noise,
                     const ActionBounds& bounds) {
  const torch::Tensor std = policy.log_std.exp();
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
