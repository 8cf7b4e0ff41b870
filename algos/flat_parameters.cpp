#include "algos/flat_parameters.h"

#include <cmath>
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

namespace {
constexpr double kRmspropAlpha = 0.99, kAdamBeta1 = 0.9, kAdamBeta2 = 0.999, kEps = 1e-8;
}

FlatOptimizer::Kind FlatOptimizer::kind_from(const std::string& name, const std::string& field) {
  if (name == "rmsprop") return Kind::kRMSprop;
  if (name == "adam") return Kind::kAdam;
  throw core::Error("", field,
                    "expected \"rmsprop\" (the paper's) or \"adam\", got \"" + name + "\"");
}

FlatOptimizer::FlatOptimizer(torch::Tensor values, torch::Tensor grads, double lr,
                             double weight_decay, Kind kind)
    : kind_(kind),
      values_(std::move(values)),
      grads_(std::move(grads)),
      square_avg_(torch::zeros_like(values_)),
      decayed_(torch::empty_like(values_)),
      denominator_(torch::empty_like(values_)),
      lr_(lr),
      weight_decay_(weight_decay) {
  if (kind_ == Kind::kAdam) exp_avg_ = torch::zeros_like(values_);
}

void FlatOptimizer::step() {
  torch::NoGradGuard no_grad;
  // In place and into buffers made once: a temporary of the whole range per step would be a
  // fresh mmap of megabytes (page faults: measured 24 % of a training's time in the kernel).
  const torch::Tensor* g = &grads_;
  if (weight_decay_ != 0) {
    torch::add_out(decayed_, grads_, values_, weight_decay_);
    g = &decayed_;
  }
  ++steps_;
  if (kind_ == Kind::kRMSprop) {
    square_avg_.mul_(kRmspropAlpha).addcmul_(*g, *g, 1 - kRmspropAlpha);
    torch::sqrt_out(denominator_, square_avg_).add_(kEps);
    values_.addcdiv_(*g, denominator_, -lr_);
    return;
  }
  const double t = static_cast<double>(steps_);
  const double correction1 = 1 - std::pow(kAdamBeta1, t);
  const double correction2 = 1 - std::pow(kAdamBeta2, t);
  exp_avg_.mul_(kAdamBeta1).add_(*g, 1 - kAdamBeta1);
  square_avg_.mul_(kAdamBeta2).addcmul_(*g, *g, 1 - kAdamBeta2);
  torch::sqrt_out(denominator_, square_avg_).div_(std::sqrt(correction2)).add_(kEps);
  values_.addcdiv_(exp_avg_, denominator_, -lr_ / correction1);
}

std::vector<torch::Tensor> FlatOptimizer::state() const {
  if (kind_ == Kind::kAdam) return {square_avg_, exp_avg_};
  return {square_avg_};
}

void FlatOptimizer::save(torch::serialize::OutputArchive& archive) const {
  archive.write("square_avg", square_avg_);
  if (kind_ == Kind::kAdam) archive.write("exp_avg", exp_avg_);
  archive.write("steps", torch::tensor({steps_}, torch::kLong));
}

void FlatOptimizer::load(torch::serialize::InputArchive& archive) {
  torch::Tensor v, m, s;
  archive.read("square_avg", v);
  archive.read("steps", s);
  const bool saved_adam = archive.try_read("exp_avg", m);
  if (saved_adam != (kind_ == Kind::kAdam))
    throw core::Error("", "exp_avg",
                      std::string("the checkpoint's optimiser is ") +
                          (saved_adam ? "adam" : "rmsprop") + ", this run's " + name(kind_) +
                          " (sac.optimizer: resume with the optimiser the run began with)");
  auto check = [&](const char* field, const torch::Tensor& saved, const torch::Tensor& ours) {
    if (saved.sizes() != ours.sizes())
      throw core::Error("", field,
                        "has " + std::to_string(saved.numel()) +
                            " values in the checkpoint, the networks " +
                            std::to_string(ours.numel()) + " (another architecture or size)");
  };
  check("square_avg", v, square_avg_);
  if (saved_adam) check("exp_avg", m, exp_avg_);
  torch::NoGradGuard no_grad;
  square_avg_.copy_(v);
  if (saved_adam) exp_avg_.copy_(m);
  steps_ = s.item<int64_t>();
}

void FlatOptimizer::reset() {
  square_avg_.zero_();
  if (exp_avg_.defined()) exp_avg_.zero_();
  steps_ = 0;
}

}  // namespace itorl::algos
