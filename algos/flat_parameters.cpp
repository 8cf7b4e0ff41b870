#include "algos/flat_parameters.h"

#include <numeric>

#include "core/error.h"

namespace itorl::algos {

FlatParameters::FlatParameters(std::vector<torch::Tensor> params, std::vector<size_t> sections,
                               bool with_grads)
    : params_(std::move(params)) {
  if (sections.empty()) sections = {params_.size()};
  if (std::accumulate(sections.begin(), sections.end(), size_t{0}) != params_.size())
    throw core::Error("", "FlatParameters", "the sections do not cover the parameters");
  int64_t total = 0;
  for (const auto& p : params_) {
    if (p.scalar_type() != torch::kFloat32)
      throw core::Error("", "FlatParameters", "parameters must be float32");
    offsets_.push_back(total);
    total += p.numel();
  }
  size_t first = 0;
  for (size_t count : sections) {
    const int64_t begin = first < params_.size() ? offsets_[first] : total;
    const int64_t end = first + count < params_.size() ? offsets_[first + count] : total;
    section_begin_.push_back(begin);
    section_size_.push_back(end - begin);
    first += count;
  }
  values_ = torch::zeros({total});
  if (with_grads) grads_ = torch::zeros({total});
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < params_.size(); ++i) {
    auto& p = params_[i];
    for (size_t j = 0; j < i; ++j)
      if (p.is_same(params_[j]))
        throw core::Error("", "FlatParameters", "a parameter is given twice");
    const torch::Tensor slot = values_.narrow(0, offsets_[i], p.numel()).view(p.sizes());
    slot.copy_(p);
    p.set_data(slot);
    if (with_grads) p.mutable_grad() = grads_.narrow(0, offsets_[i], p.numel()).view(p.sizes());
  }
}

torch::Tensor FlatParameters::section_values(size_t k) const {
  return values_.narrow(0, section_begin_.at(k), section_size_.at(k));
}

torch::Tensor FlatParameters::section_grads(size_t k) const {
  return grads_.narrow(0, section_begin_.at(k), section_size_.at(k));
}

void FlatParameters::zero_grad() {
  if (grads_.defined()) grads_.zero_();
}

namespace {

bool views(const torch::Tensor& t, const torch::Tensor& buffer, int64_t offset) {
  return t.defined() && t.storage().is_alias_of(buffer.storage()) && t.storage_offset() == offset &&
         t.is_contiguous();
}

}  // namespace

bool FlatParameters::attached() const {
  for (size_t i = 0; i < params_.size(); ++i) {
    if (!views(params_[i], values_, offsets_[i])) return false;
    if (grads_.defined() && !views(params_[i].grad(), grads_, offsets_[i])) return false;
  }
  return true;
}

void FlatParameters::rebind() {
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < params_.size(); ++i) {
    auto& p = params_[i];
    if (!views(p, values_, offsets_[i])) {
      const torch::Tensor slot = values_.narrow(0, offsets_[i], p.numel()).view(p.sizes());
      slot.copy_(p);
      p.set_data(slot);
    }
    if (grads_.defined() && !views(p.grad(), grads_, offsets_[i])) {
      const torch::Tensor slot = grads_.narrow(0, offsets_[i], p.numel()).view(p.sizes());
      if (p.grad().defined()) slot.copy_(p.grad());
      p.mutable_grad() = slot;
    }
  }
}

FlatRMSprop::FlatRMSprop(torch::Tensor values, torch::Tensor grads, double lr, double weight_decay,
                         double alpha, double eps)
    : values_(std::move(values)),
      grads_(std::move(grads)),
      square_avg_(torch::zeros_like(values_)),
      decayed_(torch::empty_like(values_)),
      denominator_(torch::empty_like(values_)),
      lr_(lr),
      weight_decay_(weight_decay),
      alpha_(alpha),
      eps_(eps) {}

void FlatRMSprop::step() {
  torch::NoGradGuard no_grad;
  // In place and into buffers made once: a temporary of the whole range per step would be a
  // fresh mmap of megabytes (page faults: measured 24 % of a training's time in the kernel).
  const torch::Tensor* g = &grads_;
  if (weight_decay_ != 0) {
    torch::add_out(decayed_, grads_, values_, weight_decay_);
    g = &decayed_;
  }
  square_avg_.mul_(alpha_).addcmul_(*g, *g, 1 - alpha_);
  torch::sqrt_out(denominator_, square_avg_).add_(eps_);
  values_.addcdiv_(*g, denominator_, -lr_);
  ++steps_;
}

void FlatRMSprop::save(torch::serialize::OutputArchive& archive) const {
  archive.write("square_avg", square_avg_);
  archive.write("steps", torch::tensor({steps_}, torch::kLong));
}

void FlatRMSprop::load(torch::serialize::InputArchive& archive) {
  torch::Tensor v, s;
  archive.read("square_avg", v);
  archive.read("steps", s);
  if (v.sizes() != square_avg_.sizes())
    throw core::Error("", "square_avg",
                      "has " + std::to_string(v.numel()) +
                          " values in the checkpoint, the networks " +
                          std::to_string(square_avg_.numel()) + " (another architecture or size)");
  torch::NoGradGuard no_grad;
  square_avg_.copy_(v);
  steps_ = s.item<int64_t>();
}

void FlatRMSprop::reset() {
  square_avg_.zero_();
  steps_ = 0;
}

}  // namespace itorl::algos
