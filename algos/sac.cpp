#include "algos/sac.h"

#include <cmath>
#include <cstdio>

#include "algos/checkpoint.h"
#include "core/error.h"

namespace itorl::algos {

void validate(const SacOptions& options) {
  FlatOptimizer::kind_from(options.optimizer, "sac.optimizer");
}

SAC::SAC(std::shared_ptr<models::Actor> actor, std::shared_ptr<models::CriticEnsemble> critics,
         std::shared_ptr<models::CriticEnsemble> targets, int64_t action_dim, SacOptions options,
         models::ActionBounds bounds, bool privileged_critic)
    : actor_(std::move(actor)),
      critics_(std::move(critics)),
      targets_(std::move(targets)),
      options_(options),
      bounds_(std::move(bounds)),
      privileged_(privileged_critic) {
  if (!(options.initial_alpha > 0)) throw core::Error("", "sac.initial_alpha", "must be positive");
  if (options.batch_size < 1) throw core::Error("", "sac.batch_size", "must be >= 1");
  if (!actor_ || !critics_ || !targets_) throw core::Error("", "sac", "needs an actor and critics");
  if (critics_->size() < 2 || targets_->size() != critics_->size())
    throw core::Error("", "critic",
                      "SAC needs two or more critics and as many targets (got " +
                          std::to_string(critics_->size()) + " and " +
                          std::to_string(targets_->size()) + ")");
  models::copy_by_name(*critics_, *targets_);
  for (auto& p : targets_->parameters()) p.set_requires_grad(false);
  targets_->eval();
  log_alpha_ = torch::full({1}, std::log(options.initial_alpha)).set_requires_grad(true);
  target_entropy_ =
      options.target_entropy != 0 ? options.target_entropy : -static_cast<double>(action_dim);
  const auto actor_params = actor_->parameters(), critic_params = critics_->parameters();
  std::vector<torch::Tensor> all = actor_params;
  all.insert(all.end(), critic_params.begin(), critic_params.end());
  all.push_back(log_alpha_);
  flat_ = FlatParameters(all, {actor_params.size(), critic_params.size(), 1});
  // The soft update pairs the buffers element by element: the same layout, parameter by parameter.
  const auto target_params = targets_->parameters();
  if (target_params.size() != critic_params.size())
    throw core::Error("", "critic", "the targets are not of the critics' architecture");
  for (size_t i = 0; i < target_params.size(); ++i)
    if (target_params[i].sizes() != critic_params[i].sizes())
      throw core::Error("", "critic", "the targets are not of the critics' architecture");
  target_flat_ = FlatParameters(target_params, {}, /*with_grads=*/false);
  const auto kind = FlatOptimizer::kind_from(options.optimizer, "sac.optimizer");
  actor_opt_ = FlatOptimizer(flat_.section_values(0), flat_.section_grads(0), options.actor_lr,
                             options.weight_decay, kind);
  critic_opt_ = FlatOptimizer(flat_.section_values(1), flat_.section_grads(1), options.critic_lr,
                              options.weight_decay, kind);
  alpha_opt_ =
      FlatOptimizer(flat_.section_values(2), flat_.section_grads(2), options.alpha_lr, 0.0, kind);
}

std::vector<torch::Tensor> SAC::state_buffers() const {
  std::vector<torch::Tensor> out = {flat_.values(), target_flat_.values()};
  for (const FlatOptimizer* o : {&actor_opt_, &critic_opt_, &alpha_opt_})
    for (const auto& t : o->state()) out.push_back(t);
  return out;
}

std::vector<torch::Tensor> SAC::parameters() const {
  std::vector<torch::Tensor> out = actor_->parameters();
  for (const auto& p : critics_->parameters()) out.push_back(p);
  out.push_back(log_alpha_);
  return out;
}

std::vector<Algorithm::Section> SAC::sections() const {
  return {{"actor", flat_.section_values(0), flat_.section_grads(0)},
          {"critics", flat_.section_values(1), flat_.section_grads(1)},
          {"temperature (log alpha)", flat_.section_values(2), flat_.section_grads(2)}};
}

std::map<std::string, double> SAC::compute_gradients(const Batch& b) {
  actor_->train();
  critics_->train();
  const models::DemoBatch& demos = b.demos;
  const torch::Tensor alpha = log_alpha_.exp().detach();
  // What the critics see: the states, or (privileged) the states with their features beside
  // them, the visited ones and the demo's (the actor sees the states alone).
  if (privileged_ && !(b.features.defined() && b.next_features.defined()))
    throw core::Error(
        "", "critic.privileged",
        "a privileged critic needs batches with features (a replay that stores them)");
  const models::DemoBatch critic_demos = privileged_ ? demos.with_features() : demos;
  const torch::Tensor critic_obs =
      privileged_ ? torch::cat({b.observations, b.features}, 1) : b.observations;
  const torch::Tensor critic_next =
      privileged_ ? torch::cat({b.next_observations, b.next_features}, 1) : b.next_observations;

  // The actor encodes the demos once; its detached copy serves every call without gradient.
  const models::DemoContext actor_ctx = actor_->encode(demos);
  const models::DemoContext actor_fixed = actor_ctx.detached();
  torch::Tensor policy_on_demo, target;
  const int64_t B = b.observations.size(0);
  {
    torch::NoGradGuard no_grad;
    // The query path without dropout here, as the actor acts (the demo encoding is shared).
    actor_->eval();
    // One pass of the actor for both of its uses without gradient: its action on every expert
    // state (the critics' values, paper Fig. 9) and the next action of every sample.
    const auto D = demos.demos(), T = demos.states.size(1), S = demos.states.size(2);
    const models::DemoBatch both =
        demos.with_index(torch::cat({torch::arange(D).repeat_interleave(T), demos.index}));
    // forward(), not infer(): hundreds of rows, where the grouped products are faster.
    const models::PolicyOutput out = actor_->forward(
        torch::cat({demos.states.reshape({D * T, S}), b.next_observations}), actor_fixed, both);
    const models::PolicyOutput on_demo{out.mean.narrow(0, 0, D * T),
                                       out.log_std.narrow(0, 0, D * T)};
    const models::PolicyOutput next_policy{out.mean.narrow(0, D * T, B),
                                           out.log_std.narrow(0, D * T, B)};
    policy_on_demo = models::sample_policy(on_demo, true, bounds_).action.reshape({D, T, -1});
    const models::DemoContext target_ctx = targets_->encode(critic_demos, policy_on_demo);
    const models::Sample next = b.noise.defined()
                                    ? models::sample_policy(next_policy, b.noise[0], bounds_)
                                    : models::sample_policy(next_policy, false, bounds_);
    const torch::Tensor q_next =
        targets_->forward(critic_next, next.action, target_ctx, critic_demos).amin(0);
    target = b.rewards + options_.gamma * (1 - b.terminated) * (q_next - alpha * next.log_prob);
    if (options_.target_clip > 0)
      target = target.clamp(-options_.target_clip, options_.target_clip);
    actor_->train();
  }
  const models::PolicyOutput policy = actor_->forward(b.observations, actor_ctx, demos);
  const models::Sample pi = b.noise.defined() ? models::sample_policy(policy, b.noise[1], bounds_)
                                              : models::sample_policy(policy, false, bounds_);
  // Q(s, a) and Q(s, π(s)) in two passes (one pass over the rows of both would save
  // operations but double the rows of both backward passes: measured slower).
  const models::DemoContext critic_ctx = critics_->encode(critic_demos, policy_on_demo);
  const torch::Tensor q =
      critics_->forward(critic_obs, b.actions, critic_ctx, critic_demos);  // (E, B)
  // Every critic's loss, summed: 0.5 Σ_e mean_i (Q_e(s_i, a_i) - y_i)².
  const torch::Tensor critic_loss = 0.5 * (q - target).pow(2).mean(1).sum();
  const torch::Tensor q_pi =
      critics_->forward(critic_obs, pi.action, critic_ctx, critic_demos).amin(0);
  const torch::Tensor actor_loss = (alpha * pi.log_prob - q_pi).mean();
  const torch::Tensor alpha_loss = -(log_alpha_ * (pi.log_prob.detach() + target_entropy_)).mean();

  // The actor's gradient is taken for the actor's parameters only: autograd then skips the
  // critics' weight gradients on the Q(s, π(s)) path and the critics' demo encodings, which
  // the actor loss would otherwise pay for and throw away. The graph is kept for the critic
  // loss, which shares the critics' encodings. Every gradient accumulates into the one
  // buffer (flat_), zeroed here in one operation.
  if (!flat_.attached()) flat_.rebind();  // a caller replaced a parameter's data or .grad
  flat_.zero_grad();
  torch::autograd::backward({actor_loss}, {}, /*retain_graph=*/true, /*create_graph=*/false,
                            actor_->parameters());
  critic_loss.backward();
  alpha_loss.backward();
  return {{"critic_loss", critic_loss.item<double>()},
          {"actor_loss", actor_loss.item<double>()},
          {"alpha", alpha.item<double>()},
          {"q", q[0].mean().item<double>()},
          {"entropy", -pi.log_prob.mean().item<double>()}};
}

void SAC::apply_gradients() {
  actor_opt_.step();
  critic_opt_.step();
  alpha_opt_.step();
  torch::NoGradGuard no_grad;
  target_flat_.values().mul_(1 - options_.tau).add_(flat_.section_values(1), options_.tau);
  ++updates_;
}

void SAC::save(torch::serialize::OutputArchive& archive) const {
  auto sub = [&](const char* name, const torch::nn::Module& m) {
    torch::serialize::OutputArchive a;
    m.save(a);
    archive.write(name, a);
  };
  sub("actor", *actor_);
  sub("critics", *critics_);
  sub("targets", *targets_);
  auto opt = [&](const char* name, const FlatOptimizer& o) {
    torch::serialize::OutputArchive a;
    o.save(a);
    archive.write(name, a);
  };
  // "actor_rmsprop" (every itorl) or "actor_adam": the name says which optimiser's state it is.
  const std::string kind = FlatOptimizer::name(actor_opt_.kind());
  opt(("actor_" + kind).c_str(), actor_opt_);
  opt(("critic_" + kind).c_str(), critic_opt_);
  opt(("alpha_" + kind).c_str(), alpha_opt_);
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
  torch::serialize::InputArchive probe;
  const bool separate = !archive.try_read("critics", probe) && archive.try_read("critic1", probe);
  if (separate) {
    // itorl < 0.3: critic1, critic2 (target1, target2) are the members of the ensembles.
    auto members = [&](const char* prefix, models::CriticEnsemble& ensemble) {
      for (int64_t i = 0; i < ensemble.size(); ++i) {
        const std::string name = prefix + std::to_string(i + 1);
        auto single = ensemble.make_member();
        sub(name.c_str(), *single);
        ensemble.load_member(i, *single);
      }
    };
    members("critic", *critics_);
    members("target", *targets_);
  } else {
    sub("critics", *critics_);
    sub("targets", *targets_);
  }
  // torch's Module::load gives every parameter new storage: back into the buffers.
  flat_.rebind();
  target_flat_.rebind();
  const std::string kind = FlatOptimizer::name(actor_opt_.kind());
  const std::string other = FlatOptimizer::name(actor_opt_.kind() == FlatOptimizer::Kind::kAdam
                                                    ? FlatOptimizer::Kind::kRMSprop
                                                    : FlatOptimizer::Kind::kAdam);
  if (archive.try_read("actor_" + other, probe))
    throw core::Error("", "sac.optimizer",
                      "the checkpoint's optimiser is " + other + ", this run's " + kind +
                          ": resume with the optimiser the run began with");
  if (archive.try_read("actor_" + kind, probe)) {
    auto opt = [&](const char* name, FlatOptimizer& o) {
      torch::serialize::InputArchive a;
      archive.read(name, a);
      try {
        o.load(a);
      } catch (const core::Error& e) {
        throw core::Error("", std::string(name) + "/" + e.field(), e.message());
      }
    };
    opt(("actor_" + kind).c_str(), actor_opt_);
    opt(("critic_" + kind).c_str(), critic_opt_);
    opt(("alpha_" + kind).c_str(), alpha_opt_);
  } else {
    for (FlatOptimizer* o : {&actor_opt_, &critic_opt_, &alpha_opt_}) o->reset();
    std::fprintf(stderr,
                 "itorl: note: this checkpoint was written by itorl < 0.3%s; the RMSprop "
                 "averages restart\n",
                 separate ? " (separate twin critics, mapped into the critic ensemble)" : "");
  }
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
