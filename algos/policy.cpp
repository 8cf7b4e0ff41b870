#include "algos/policy.h"

#include <map>

namespace itorl::algos {

models::ActionBounds action_bounds(const envs::EnvSpec& spec, double scale) {
  std::vector<float> low(spec.action_low.size()), high(spec.action_high.size());
  for (size_t i = 0; i < low.size() && i < high.size(); ++i) {
    const double centre = (spec.action_high[i] + spec.action_low[i]) / 2,
                 half = (spec.action_high[i] - spec.action_low[i]) / 2;
    // scale 1: the bounds themselves, not centre ± half recomputed (bit for bit as before)
    low[i] = static_cast<float>(scale == 1.0 ? spec.action_low[i] : centre - scale * half);
    high[i] = static_cast<float>(scale == 1.0 ? spec.action_high[i] : centre + scale * half);
  }
  return {low, high};
}

void DemoPolicy::set_demos(const std::vector<const core::Demo*>& demos) {
  if (valid_ && demos == demos_) return;
  demos_ = demos;
  valid_ = false;
}

core::MatrixRF DemoPolicy::act(const core::MatrixRF& observations, bool deterministic,
                               torch::Tensor* attention) {
  c10::InferenceMode inference;  // lighter than NoGradGuard: no version counters, no views tracked
  actor_.eval();
  if (!valid_) {
    std::vector<const core::Demo*> unique;
    std::map<const core::Demo*, int64_t> slot;
    std::vector<int64_t> index;
    for (const core::Demo* d : demos_) {
      auto it = slot.find(d);
      if (it == slot.end()) {
        it = slot.emplace(d, static_cast<int64_t>(unique.size())).first;
        unique.push_back(d);
      }
      index.push_back(it->second);
    }
    batch_ = models::make_demo_batch(unique, index);
    context_ = actor_.encode(batch_);
    valid_ = true;
  }
  // Read only, within this call: no copy.
  const torch::Tensor obs = torch::from_blob(const_cast<float*>(observations.data()),
                                             {observations.rows(), observations.cols()});
  models::PolicyOutput out;
  if (attention) {  // the weights come from torch's path
    std::vector<torch::Tensor> weights;
    out = actor_.forward(obs, context_, batch_, &weights);
    if (!weights.empty()) *attention = weights.back();
  } else {
    out = actor_.infer(obs, context_, batch_);
  }
  const torch::Tensor a = (deterministic ? models::squash(out.mean, bounds_)
                                         : models::sample_policy(out, false, bounds_).action)
                              .contiguous();
  core::MatrixRF actions(a.size(0), a.size(1));
  std::copy(a.data_ptr<float>(), a.data_ptr<float>() + a.numel(), actions.data());
  return actions;
}

}  // namespace itorl::algos
