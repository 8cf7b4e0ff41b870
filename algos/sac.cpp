#include "algos/sac.h"

#include <cmath>

#include "algos/checkpoint.h"
#include "core/error.h"

namespace itorl::algos {

void copy_parameters(const torch::nn::Module& from, torch::nn::Module& to) {
  torch::NoGradGuard no_grad;
  const auto src = from.named_parameters(true), dst = to.named_parameters(true);
  for (const auto& p : dst) p.value().copy_(src[p.key()]);
  const auto sb = from.named_buffers(true), db = to.named_buffers(true);
  for (const auto& b : db) b.value().copy_(sb[b.key()]);
}

namespace {

torch::optim::RMSpropOptions rmsprop(double lr, double weight_decay) {
  return torch::optim::RMSpropOptions(lr).weight_decay(weight_decay);
}

void soft_update(const torch::nn::Module& from, torch::nn::Module& to, double tau) {
  torch::NoGradGuard no_grad;
  const auto src = from.named_parameters(true);
  for (const auto& p : to.named_parameters(true)) p.value().mul_(1 - tau).add_(src[p.key()], tau);
}

}  // namespace

SAC::SAC(std::shared_ptr<models::Actor> actor, std::shared_ptr<models::Critic> critic1,
         std::shared_ptr<models::Critic> critic2, std::shared_ptr<models::Critic> target1,
         std::shared_ptr<models::Critic> target2, int64_t action_dim, SacOptions options,
         models::ActionBounds bounds)
    : actor_(std::move(actor)),
      critic1_(std::move(critic1)),
      critic2_(std::move(critic2)),
      target1_(std::move(target1)),
      target2_(std::move(target2)),
      options_(options),
      bounds_(std::move(bounds)) {
  if (!(options.initial_alpha > 0)) throw core::Error("", "sac.initial_alpha", "must be positive");
  if (options.batch_size < 1) throw core::Error("", "sac.batch_size", "must be >= 1");
  copy_parameters(*critic1_, *target1_);
  copy_parameters(*critic2_, *target2_);
  for (auto& p : target1_->parameters()) p.set_requires_grad(false);
  for (auto& p : target2_->parameters()) p.set_requires_grad(false);
  target1_->eval();
  target2_->eval();
  log_alpha_ = torch::full({1}, std::log(options.initial_alpha)).set_requires_grad(true);
  target_entropy_ =
      options.target_entropy != 0 ? options.target_entropy : -static_cast<double>(action_dim);
  actor_opt_ = std::make_unique<torch::optim::RMSprop>(
      actor_->parameters(), rmsprop(options.actor_lr, options.weight_decay));
  auto critic_params = critic1_->parameters();
  for (const auto& p : critic2_->parameters()) critic_params.push_back(p);
  critic_opt_ = std::make_unique<torch::optim::RMSprop>(
      critic_params, rmsprop(options.critic_lr, options.weight_decay));
  alpha_opt_ = std::make_unique<torch::optim::RMSprop>(std::vector<torch::Tensor>{log_alpha_},
                                                       rmsprop(options.alpha_lr, 0.0));
}

std::vector<torch::Tensor> SAC::parameters() const {
  std::vector<torch::Tensor> out = actor_->parameters();
  for (const auto* critic : {&critic1_, &critic2_})
    for (const auto& p : (*critic)->parameters()) out.push_back(p);
  out.push_back(log_alpha_);
  return out;
}

std::map<std::string, double> SAC::compute_gradients(const Batch& b) {
  actor_->train();
  critic1_->train();
  critic2_->train();
  const models::DemoBatch& demos = b.demos;
  const torch::Tensor alpha = log_alpha_.exp().detach();

  // The actor encodes the demos once; its detached copy serves every call without gradient.
  const models::DemoContext actor_ctx = actor_->encode(demos);
  const models::DemoContext actor_fixed = actor_ctx.detached();
  torch::Tensor policy_on_demo, target;
  models::DemoContext target1_ctx, target2_ctx;
  {
    torch::NoGradGuard no_grad;
    // The query path without dropout here, as the actor acts (the demo encoding is shared).
    actor_->eval();
    // The actor's action on every expert state: the critics' values (paper Fig. 9).
    const models::DemoBatch over_states = demos.over_demo_states();
    const auto D = demos.demos(), T = demos.states.size(1), S = demos.states.size(2);
    policy_on_demo = models::sample_policy(actor_->forward(demos.states.reshape({D * T, S}),
                                                           actor_fixed, over_states),
                                           true, bounds_)
                         .action.reshape({D, T, -1});
    target1_ctx = target1_->encode(demos, policy_on_demo);
    target2_ctx = target2_->encode(demos, policy_on_demo);
    const models::Sample next = models::sample_policy(
        actor_->forward(b.next_observations, actor_fixed, demos), false, bounds_);
    const torch::Tensor q_next =
        torch::min(target1_->forward(b.next_observations, next.action, target1_ctx, demos),
                   target2_->forward(b.next_observations, next.action, target2_ctx, demos));
    target = b.rewards + options_.gamma * (1 - b.terminated) * (q_next - alpha * next.log_prob);
    if (options_.target_clip > 0)
      target = target.clamp(-options_.target_clip, options_.target_clip);
    actor_->train();
  }
  const models::DemoContext critic1_ctx = critic1_->encode(demos, policy_on_demo);
  const models::DemoContext critic2_ctx = critic2_->encode(demos, policy_on_demo);
  const torch::Tensor q1 = critic1_->forward(b.observations, b.actions, critic1_ctx, demos);
  const torch::Tensor q2 = critic2_->forward(b.observations, b.actions, critic2_ctx, demos);
  const torch::Tensor critic_loss =
      0.5 * ((q1 - target).pow(2).mean() + (q2 - target).pow(2).mean());

  const models::Sample pi =
      models::sample_policy(actor_->forward(b.observations, actor_ctx, demos), false, bounds_);
  const torch::Tensor q_pi =
      torch::min(critic1_->forward(b.observations, pi.action, critic1_ctx, demos),
                 critic2_->forward(b.observations, pi.action, critic2_ctx, demos));
  const torch::Tensor actor_loss = (alpha * pi.log_prob - q_pi).mean();
  const torch::Tensor alpha_loss = -(log_alpha_ * (pi.log_prob.detach() + target_entropy_)).mean();

  // The actor's gradient is taken for the actor's parameters only: autograd then skips the
  // critics' weight gradients on the Q(s, π(s)) path and the critics' demo encodings, which
  // the actor loss would otherwise pay for and throw away. The graph is kept for the critic
  // loss, which shares the critics' encodings.
  // The gradients are handed over as they come (some are views, which torch 1.13's
  // zero_grad cannot detach in place: the actor's are replaced, never zeroed).
  critic_opt_->zero_grad();
  alpha_opt_->zero_grad();
  const std::vector<torch::Tensor> actor_params = actor_->parameters();
  const auto actor_grads = torch::autograd::grad({actor_loss}, actor_params, {},
                                                 /*retain_graph=*/true, /*create_graph=*/false,
                                                 /*allow_unused=*/true);
  for (size_t i = 0; i < actor_params.size(); ++i) actor_params[i].mutable_grad() = actor_grads[i];
  critic_loss.backward();
  alpha_loss.backward();
  return {{"critic_loss", critic_loss.item<double>()},
          {"actor_loss", actor_loss.item<double>()},
          {"alpha", alpha.item<double>()},
          {"q", q1.mean().item<double>()},
          {"entropy", -pi.log_prob.mean().item<double>()}};
}

void SAC::apply_gradients() {
  actor_opt_->step();
  critic_opt_->step();
  alpha_opt_->step();
  soft_update(*critic1_, *target1_, options_.tau);
  soft_update(*critic2_, *target2_, options_.tau);
  ++updates_;
}

void SAC::save(torch::serialize::OutputArchive& archive) const {
  auto sub = [&](const char* name, const torch::nn::Module& m) {
    torch::serialize::OutputArchive a;
    m.save(a);
    archive.write(name, a);
  };
  sub("actor", *actor_);
  sub("critic1", *critic1_);
  sub("critic2", *critic2_);
  sub("target1", *target1_);
  sub("target2", *target2_);
  auto opt = [&](const char* name, const torch::optim::Optimizer& o) {
    torch::serialize::OutputArchive a;
    o.save(a);
    archive.write(name, a);
  };
  opt("actor_opt", *actor_opt_);
  opt("critic_opt", *critic_opt_);
  opt("alpha_opt", *alpha_opt_);
  archive.write("log_alpha", log_alpha_.detach());
  archive.write("updates", torch::tensor({updates_}, torch::kLong));
}

void SAC::load(torch::serialize::InputArchive& archive) {
  auto sub = [&](const char* name, torch::nn::Module& m) {
    torch::serialize::InputArchive a;
    archive.read(name, a);
    load_checked(a, m, name);
  };
  sub("actor", *actor_);
  sub("critic1", *critic1_);
  sub("critic2", *critic2_);
  sub("target1", *target1_);
  sub("target2", *target2_);
  auto opt = [&](const char* name, torch::optim::Optimizer& o) {
    torch::serialize::InputArchive a;
    archive.read(name, a);
    o.load(a);
  };
  opt("actor_opt", *actor_opt_);
  opt("critic_opt", *critic_opt_);
  opt("alpha_opt", *alpha_opt_);
  torch::Tensor la, up;
  archive.read("log_alpha", la);
  {
    torch::NoGradGuard no_grad;
    log_alpha_.copy_(la);
  }
  archive.read("updates", up);
  updates_ = up[0].item<int64_t>();
}

}  // namespace itorl::algos
