#include "algos/imitator.h"

#include <torch/torch.h>

#include <cmath>

#include "algos/policy.h"
#include "algos/policy_file.h"
#include "algos/run_networks.h"
#include "core/error.h"
#include "envs/registry.h"

namespace itorl {

struct Imitator::Impl {
  algos::LoadedPolicy policy;
  envs::EnvSpec spec;
  std::string suite;
  std::unique_ptr<algos::DemoPolicy> acting;
  std::vector<core::Demo> demos;  // the copies the encoding refers to; empty: none set yet

  void check(const core::Demo& demo, const std::string& what) const {
    if (demo.length() < 1) throw core::Error("", what, "has no step to follow");
    if (demo.observations.cols() != policy.observation_dim ||
        demo.actions.cols() != policy.action_dim)
      throw core::Error(
          "", what,
          "observations of " + std::to_string(demo.observations.cols()) + " and actions of " +
              std::to_string(demo.actions.cols()) + " values; the policy (" + suite + ") takes " +
              std::to_string(policy.observation_dim) + " and " + std::to_string(policy.action_dim));
    const Eigen::Index T = demo.length();
    if (demo.observations.rows() != T + 1)
      throw core::Error("", what + ".observations",
                        std::to_string(demo.observations.rows()) + " rows for " +
                            std::to_string(T) +
                            " actions: expected T+1 = " + std::to_string(T + 1) +
                            " (the states before each action and the last)");
    if (demo.features.size() > 0 &&
        (demo.features.rows() != T + 1 || demo.features.cols() != spec.feature_dim))
      throw core::Error("", what + ".features",
                        "expected shape (" + std::to_string(T + 1) + ", " +
                            std::to_string(spec.feature_dim) + ") (T+1, " + suite +
                            "'s feature_dim), got (" + std::to_string(demo.features.rows()) + ", " +
                            std::to_string(demo.features.cols()) + ")");
    if (static_cast<int>(demo.task.task_param.size()) != spec.task_param_dim)
      throw core::Error("", what + ".task_param",
                        "expected " + std::to_string(spec.task_param_dim) + " values (" + suite +
                            "'s task_param_dim), got " +
                            std::to_string(demo.task.task_param.size()));
    if (!demo.observations.allFinite() || !demo.actions.allFinite())
      throw core::Error("", what, "non-finite values in its observations or actions");
  }
  // Takes `copies` as the demos to act on. The copies may live where the last ones did:
  // DemoPolicy, which keys its cached encoding on the demos' addresses, is told they changed.
  void take(std::vector<core::Demo> copies) {
    demos = std::move(copies);
    acting->invalidate();
    acting->set_demos(pointers());
  }
  std::vector<const core::Demo*> pointers() const {
    std::vector<const core::Demo*> out;
    for (const core::Demo& d : demos) out.push_back(&d);
    return out;
  }
  void check_observations(const core::MatrixRF& observations) const {
    if (demos.empty()) throw core::Error("", "act", "no demo yet: call set_demo() first");
    if (observations.cols() != policy.observation_dim)
      throw core::Error("", "observation",
                        "expected " + std::to_string(policy.observation_dim) + " values, got " +
                            std::to_string(observations.cols()));
    if (!observations.allFinite()) throw core::Error("", "observation", "non-finite value");
  }
};

Imitator::Imitator(const std::string& folder, ImitatorOptions options)
    : impl_(std::make_unique<Impl>()) {
  if (options.threads < 1) throw core::Error("", "threads", "must be at least 1");
  torch::set_num_threads(options.threads);
  Impl& m = *impl_;
  m.policy = algos::load_policy(folder);
  try {
    m.suite = m.policy.config.at("suite").at("name").get<std::string>();
  } catch (const nlohmann::json::exception&) {
    throw core::Error(m.policy.config_file, "suite.name", "missing: the suite it was trained on");
  }
  // The action bounds are the suite's (its spec), widened as the run's actor.action_scale says;
  // the config describes the suite and the policy as trained.
  m.spec = envs::make_suite(m.policy.config)->spec();
  if (m.spec.observation_dim != m.policy.observation_dim ||
      m.spec.action_dim != m.policy.action_dim)
    throw core::Error(m.policy.config_file, "suite.name",
                      m.suite + " has observation and action dimensions " +
                          std::to_string(m.spec.observation_dim) + " and " +
                          std::to_string(m.spec.action_dim) + ", the policy " +
                          std::to_string(m.policy.observation_dim) + " and " +
                          std::to_string(m.policy.action_dim));
  m.acting = std::make_unique<algos::DemoPolicy>(*m.policy.actor,
                                                 algos::policy_bounds(m.spec, m.policy.config));
}

Imitator::~Imitator() = default;
Imitator::Imitator(Imitator&&) noexcept = default;
Imitator& Imitator::operator=(Imitator&&) noexcept = default;

int Imitator::observation_dim() const { return static_cast<int>(impl_->policy.observation_dim); }
int Imitator::action_dim() const { return static_cast<int>(impl_->policy.action_dim); }
const std::string& Imitator::suite() const { return impl_->suite; }
int64_t Imitator::env_steps() const { return impl_->policy.env_steps; }
const std::vector<double>& Imitator::action_low() const { return impl_->spec.action_low; }
const std::vector<double>& Imitator::action_high() const { return impl_->spec.action_high; }

void Imitator::set_demo(const core::Demo& demo) {
  impl_->check(demo, "demo");
  impl_->take({demo});
}

Eigen::VectorXf Imitator::act(const Eigen::Ref<const Eigen::VectorXf>& observation, bool sample) {
  Impl& m = *impl_;
  if (m.demos.size() > 1)
    throw core::Error("", "act",
                      std::to_string(m.demos.size()) +
                          " demos are set (set_demos): act_batch() takes a row for each");
  core::MatrixRF obs(1, observation.size());
  obs.row(0) = observation.transpose();
  m.check_observations(obs);
  m.acting->set_demos(m.pointers());  // a no-op unless act_batch() spread the demo over rows
  return m.acting->act(obs, !sample).row(0).transpose();
}

void Imitator::set_demos(const std::vector<core::Demo>& demos) {
  if (demos.empty()) throw core::Error("", "demos", "none given");
  for (size_t i = 0; i < demos.size(); ++i)
    impl_->check(demos[i], "demos[" + std::to_string(i) + "]");
  impl_->take(demos);
}

core::MatrixRF Imitator::act_batch(const core::MatrixRF& observations, bool sample) {
  Impl& m = *impl_;
  m.check_observations(observations);
  const auto n = static_cast<size_t>(observations.rows());
  if (n == 0) return core::MatrixRF(0, m.policy.action_dim);
  if (m.demos.size() != 1 && m.demos.size() != n)
    throw core::Error("", "observation",
                      std::to_string(n) + " rows for " + std::to_string(m.demos.size()) +
                          " demos (set_demos): one row per demo");
  // One demo for every row: the same demo N times, encoded once (and kept while N stays).
  m.acting->set_demos(m.demos.size() == 1 ? std::vector<const core::Demo*>(n, &m.demos.front())
                                          : m.pointers());
  return m.acting->act(observations, !sample);
}

}  // namespace itorl
