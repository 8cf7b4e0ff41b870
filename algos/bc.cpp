#include "algos/bc.h"

#include <cstdio>

#include "algos/checkpoint.h"
#include "core/error.h"

namespace itorl::algos {

BC::BC(std::shared_ptr<models::Actor> actor, BcOptions options, models::ActionBounds bounds)
    : actor_(std::move(actor)), bounds_(std::move(bounds)) {
  if (!(options.lr > 0)) throw core::Error("", "bc.lr", "must be positive");
  flat_ = FlatParameters(actor_->parameters());
  optimizer_ = FlatOptimizer(flat_.values(), flat_.grads(), options.lr, options.weight_decay);
}

torch::Tensor BC::compute_loss(const Batch& b) {
  const models::DemoContext context = actor_->encode(b.demos);
  const models::Sample pi =
      models::sample_policy(actor_->forward(b.observations, context, b.demos), true, bounds_);
  return (pi.action - b.actions).pow(2).sum(-1).mean();
}

std::map<std::string, double> BC::compute_gradients(const Batch& b) {
  actor_->train();
  const torch::Tensor loss = compute_loss(b);
  if (!flat_.attached()) flat_.rebind();
  flat_.zero_grad();
  loss.backward();
  return {{"bc_loss", loss.item<double>()}};
}

void BC::apply_gradients() {
  optimizer_.step();
  ++updates_;
}

double BC::loss(const Batch& b) {
  torch::NoGradGuard no_grad;
  actor_->eval();
  const double l = compute_loss(b).item<double>();
  actor_->train();
  return l;
}

void BC::save(torch::serialize::OutputArchive& archive) const {
  torch::serialize::OutputArchive a, o;
  actor_->save(a);
  archive.write("actor", a);
  optimizer_.save(o);
  archive.write("bc_rmsprop", o);
  archive.write("updates", torch::tensor({updates_}, torch::kLong));
}

void BC::load(torch::serialize::InputArchive& archive) {
  torch::serialize::InputArchive a, o;
  archive.read("actor", a);
  load_checked(a, *actor_, "actor");
  flat_.rebind();  // torch's Module::load gives every parameter new storage
  if (archive.try_read("bc_rmsprop", o)) {
    try {
      optimizer_.load(o);
    } catch (const core::Error& e) {
      throw core::Error("", "bc_rmsprop/" + e.field(), e.message());
    }
  } else {
    optimizer_.reset();
    std::fprintf(stderr,
                 "itorl: note: this checkpoint was written by itorl < 0.3; the RMSprop averages "
                 "restart\n");
  }
  torch::Tensor up;
  archive.read("updates", up);
  updates_ = up[0].item<int64_t>();
}

}  // namespace itorl::algos
