#include "algos/collector.h"

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/failpoint.h"

namespace itorl::algos {

Collector::Collector(const envs::TaskSuite& suite, std::vector<const core::Demo*> train_demos,
                     const CollectorOptions& options, const ImitatorReward& reward,
                     ReplayBuffer& replay, DemoPolicy& policy, core::Rng& rng)
    : spec_(suite.spec()),
      train_demos_(std::move(train_demos)),
      options_(options),
      reward_(reward),
      replay_(replay),
      policy_(policy),
      rng_(rng),
      sampler_(static_cast<int>(train_demos_.size()), options.failure_weighted,
               options.failure_window) {
  const int envs = options.envs;
  if (envs < 1) throw core::Error("", "train.envs", "must be >= 1");
  if (replay.stores_features() && replay.feature_dim() != spec_.feature_dim)
    throw core::Error("", "critic.privileged",
                      "the demos have " + std::to_string(replay.feature_dim()) +
                          " features, the envs of suite " + spec_.name + " " +
                          std::to_string(spec_.feature_dim));
  // No train demos: the sampler, made first, has refused them.
  std::vector<std::unique_ptr<envs::Env>> list;
  for (int i = 0; i < envs; ++i) list.push_back(suite.make_env());
  vec_ = std::make_unique<envs::VecEnv>(std::move(list), 0, options.threads);
  episodes_.resize(static_cast<size_t>(envs));
  observations_.resize(envs, spec_.observation_dim);
  for (int i = 0; i < envs; ++i) {
    try {
      start_episode(i);
    } catch (const core::Error& e) {
      if (!options_.env_starts) throw;
      throw core::Error(
          "", "train.starts",
          "env: the envs of suite " + spec_.name +
              " cannot draw their own episodes (they need a demo's task): " + e.what());
    }
  }
  restores_ = options_.env_starts || !episodes_.front().start.empty();
}

Collector::RewardTally Collector::take_reward_tally() {
  const RewardTally t = tally_;
  tally_ = {};
  return t;
}

void Collector::set_counts(int64_t finished, int64_t successes) {
  finished_ = finished;
  successes_ = successes;
}

void Collector::start_episode(int i) {
  Episode& e = episodes_[static_cast<size_t>(i)];
  e.demo = sampler_.draw(rng_);
  e.seed = rng_.next();
  const core::Demo& d = *train_demos_[static_cast<size_t>(e.demo)];
  if (options_.env_starts) {
    e.start.clear();  // the env draws the episode from e.seed
  } else {
    // A random demo state with noise, restored as the env does it; an env that cannot restore
    // states starts at the demo's first one (an empty start).
    const auto t = static_cast<int>(rng_.below(static_cast<uint64_t>(d.length())));
    e.start = vec_->env(i).start_state(d, t, options_.start_noise, rng_);
  }
  e.actions.clear();
  reset_env(i);
}

void Collector::reset_env(int i) {
  const Episode& e = episodes_[static_cast<size_t>(i)];
  const core::Demo& d = *train_demos_[static_cast<size_t>(e.demo)];
  envs::Task task;  // env starts: none of it (the env draws its own episode from the seed)
  if (!options_.env_starts) {
    task.info = d.task;
    task.demo = &d;
    task.start = e.start;
  }
  observations_.row(i) = vec_->env(i).reset(task, e.seed).transpose();
}

int Collector::collect(bool warmup) {
  const int N = vec_->size();
  core::MatrixRF actions(N, spec_.action_dim);
  if (warmup) {
    for (Eigen::Index i = 0; i < actions.size(); ++i) {
      const auto k = static_cast<size_t>(i % actions.cols());
      actions.data()[i] =
          static_cast<float>(rng_.uniform(spec_.action_low[k], spec_.action_high[k]));
    }
  } else {
    std::vector<const core::Demo*> current;
    for (const auto& e : episodes_) current.push_back(train_demos_[static_cast<size_t>(e.demo)]);
    policy_.set_demos(current);
    actions = policy_.act(observations_, false);
  }
  std::vector<Eigen::VectorXf> features(static_cast<size_t>(N));
  for (int i = 0; i < N; ++i) features[static_cast<size_t>(i)] = vec_->env(i).features();
  const auto results = vec_->step(actions);
  for (int i = 0; i < N; ++i) {
    Episode& e = episodes_[static_cast<size_t>(i)];
    const auto& r = results[static_cast<size_t>(i)];
    const core::Demo& d = *train_demos_[static_cast<size_t>(e.demo)];
    RewardTerms terms;
    float rew = static_cast<float>(reward_(d, features[static_cast<size_t>(i)].data(),
                                           actions.row(i).data(), r.reward,
                                           r.terminated || r.truncated, &terms));
    if (reward_.options().itor) {
      tally_.state += terms.state;
      tally_.action += terms.action;
      tally_.clipped += terms.clipped;
      ++tally_.steps;
    }
    if (core::failpoint("collector.nan_reward")) rew = std::numeric_limits<float>::quiet_NaN();
    // Nothing non-finite enters the replay (a checkpoint would carry it on).
    if (!std::isfinite(rew) || !r.observation.allFinite())
      throw core::Error("", "env",
                        std::string(std::isfinite(rew) ? "the observation" : "the reward") +
                            " of a step of env " + std::to_string(i) + " (training demo " +
                            std::to_string(e.demo) + ", env reward " + std::to_string(r.reward) +
                            ") is not finite: training stopped before storing it");
    // A privileged critic's input: the features at s (read before the step) and at s'.
    Eigen::VectorXf next_features;
    if (replay_.stores_features()) next_features = vec_->env(i).features();
    replay_.add(e.demo, observations_.row(i).data(), actions.row(i).data(), rew,
                r.observation.data(), r.terminated || (options_.timeout_terminal && r.truncated),
                features[static_cast<size_t>(i)].data(), next_features.data());
    for (Eigen::Index k = 0; k < actions.cols(); ++k) e.actions.push_back(actions(i, k));
    observations_.row(i) = r.observation.transpose();
    if (r.terminated || r.truncated) {
      ++finished_;
      successes_ += r.info.success;
      sampler_.record(e.demo, r.info.success);
      start_episode(i);
    }
  }
  return N;
}

void Collector::save(torch::serialize::OutputArchive& archive) const {
  for (size_t i = 0; i < episodes_.size(); ++i) {
    const Episode& e = episodes_[i];
    const std::string p = "episode/" + std::to_string(i) + "/";
    archive.write(
        p + "demo_seed",
        torch::tensor({static_cast<int64_t>(e.demo), static_cast<int64_t>(e.seed)}, torch::kLong));
    archive.write(p + "start", torch::tensor(e.start, torch::kDouble));
    archive.write(p + "actions",
                  torch::tensor(e.actions.empty() ? std::vector<float>{} : e.actions));
  }
  if (!sampler_.weighted()) return;  // uniform draws keep nothing (checkpoints as before)
  // (demos, window) outcomes, -1 past a demo's last.
  const int64_t D = sampler_.demos(), W = sampler_.window();
  torch::Tensor t = torch::full({D, W}, -1, torch::kChar);
  auto* p = t.data_ptr<int8_t>();
  for (int64_t d = 0; d < D; ++d) {
    const auto& o = sampler_.outcomes(static_cast<int>(d));
    for (size_t k = 0; k < o.size(); ++k)
      p[d * W + static_cast<int64_t>(k)] = static_cast<int8_t>(o[k]);
  }
  archive.write("collector/outcomes", t);
}

void Collector::load(torch::serialize::InputArchive& archive) {
  const int A = spec_.action_dim;
  for (size_t i = 0; i < episodes_.size(); ++i) {
    Episode& e = episodes_[i];
    const std::string p = "episode/" + std::to_string(i) + "/";
    torch::Tensor ds, start, actions;
    archive.read(p + "demo_seed", ds);
    archive.read(p + "start", start);
    archive.read(p + "actions", actions);
    e.demo = static_cast<int>(ds[0].item<int64_t>());
    e.seed = static_cast<uint64_t>(ds[1].item<int64_t>());
    if (e.demo < 0 || e.demo >= static_cast<int>(train_demos_.size()))
      throw core::Error("", p + "demo_seed", "demo index out of range for this run's demos");
    if (actions.numel() % A != 0)
      throw core::Error("", p + "actions",
                        "expected a multiple of " + std::to_string(A) + " values (action_dim)");
    e.start.assign(start.data_ptr<double>(), start.data_ptr<double>() + start.numel());
    e.actions.assign(actions.data_ptr<float>(), actions.data_ptr<float>() + actions.numel());
    // Rebuild the episode exactly: reset with its seed and start, replay its actions.
    reset_env(static_cast<int>(i));
    for (size_t t = 0; t + static_cast<size_t>(A) <= e.actions.size();
         t += static_cast<size_t>(A)) {
      const Eigen::Map<const Eigen::VectorXf> a(e.actions.data() + t, A);
      observations_.row(static_cast<Eigen::Index>(i)) =
          vec_->env(static_cast<int>(i)).step(a).observation.transpose();
    }
  }
  if (!sampler_.weighted()) return;
  torch::Tensor t;
  const std::string key = "collector/outcomes";
  if (!archive.try_read(key, t))
    throw core::Error("", key,
                      "missing: the checkpoint was written without train.failure_weighted (resume "
                      "with the run's own config)");
  const int64_t D = sampler_.demos(), W = sampler_.window();
  if (t.scalar_type() != torch::kChar || t.dim() != 2 || t.size(0) != D || t.size(1) != W)
    throw core::Error("", key,
                      "expected int8 (" + std::to_string(D) + " demos, " + std::to_string(W) +
                          " episodes of train.failure_window)");
  t = t.contiguous();
  const auto* p = t.data_ptr<int8_t>();
  for (int64_t d = 0; d < D; ++d) {
    std::vector<uint8_t> o;
    for (int64_t k = 0; k < W && p[d * W + k] >= 0; ++k)
      o.push_back(static_cast<uint8_t>(p[d * W + k]));
    try {
      sampler_.set_outcomes(static_cast<int>(d), std::move(o));
    } catch (const core::Error& e) {
      throw core::Error("", key, e.message());
    }
  }
}

}  // namespace itorl::algos
