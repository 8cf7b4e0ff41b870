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
  core::Demo demo;  // the copy the encoding refers to
  bool has_demo = false;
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
  Impl& m = *impl_;
  if (demo.length() < 1) throw core::Error("", "demo", "has no step to follow");
  if (demo.observations.cols() != m.policy.observation_dim ||
      demo.actions.cols() != m.policy.action_dim)
    throw core::Error("", "demo",
                      "observations of " + std::to_string(demo.observations.cols()) +
                          " and actions of " + std::to_string(demo.actions.cols()) +
                          " values; the policy (" + m.suite + ") takes " +
                          std::to_string(m.policy.observation_dim) + " and " +
                          std::to_string(m.policy.action_dim));
  if (!demo.observations.allFinite() || !demo.actions.allFinite())
    throw core::Error("", "demo", "non-finite values in its observations or actions");
  m.demo = demo;
  // The copy lives at the same address as the last demo's: DemoPolicy, which keys its cached
  // encoding on the demos' addresses, must be told it changed.
  m.acting->invalidate();
  m.acting->set_demos({&m.demo});
  m.has_demo = true;
}

Eigen::VectorXf Imitator::act(const Eigen::Ref<const Eigen::VectorXf>& observation, bool sample) {
  Impl& m = *impl_;
  if (!m.has_demo) throw core::Error("", "act", "no demo yet: call set_demo() first");
  if (observation.size() != m.policy.observation_dim)
    throw core::Error("", "observation",
                      "expected " + std::to_string(m.policy.observation_dim) + " values, got " +
                          std::to_string(observation.size()));
  if (!observation.allFinite()) throw core::Error("", "observation", "non-finite value");
  core::MatrixRF obs(1, observation.size());
  obs.row(0) = observation.transpose();
  return m.acting->act(obs, !sample).row(0).transpose();
}

}  // namespace itorl
