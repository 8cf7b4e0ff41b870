#include "algos/run_networks.h"

#include <algorithm>
#include <cmath>

#include "algos/policy.h"
#include "core/error.h"
#include "models/registry.h"

namespace itorl::algos {

void validate(const NormalizeOptions& o) {
  if (!std::isfinite(o.std_floor) || o.std_floor <= 0 || o.std_floor > 1e6)
    throw core::Error("", "normalize.std_floor",
                      "must be in (0, 1e6], got " + core::format_number(o.std_floor));
}

namespace {

// Mean and floored std of each column of one matrix of every training demo (its observations,
// or its features), appended to `mean` and `std_out`.
template <class Rows>
void measure(const core::DemoSet& demos, const NormalizeOptions& normalize, size_t S, Rows rows,
             std::vector<float>& mean_out, std::vector<float>& std_out) {
  std::vector<double> sum(S, 0), sq(S, 0);
  double n = 0;
  for (int i : demos.indices(core::kSplitTrain)) {
    const core::MatrixRF& o = rows(demos.demos[static_cast<size_t>(i)]);
    for (Eigen::Index r = 0; r < o.rows(); ++r, ++n)
      for (size_t c = 0; c < S; ++c) {
        sum[c] += o(r, static_cast<Eigen::Index>(c));
        sq[c] += o(r, static_cast<Eigen::Index>(c)) * o(r, static_cast<Eigen::Index>(c));
      }
  }
  std::vector<double> std(S, 1.0);
  for (size_t c = 0; c < S; ++c) {
    const double mean = n > 0 ? sum[c] / n : 0;
    mean_out.push_back(static_cast<float>(mean));
    if (n > 0) std[c] = std::sqrt(std::max(0.0, sq[c] / n - mean * mean));
  }
  double floor = normalize.std_floor;
  if (normalize.relative && S > 0) {
    std::vector<double> sorted = std;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(S / 2),
                     sorted.end());
    // With most dimensions constant on the demos the median is 0: the floor stays absolute.
    if (const double median = sorted[S / 2]; median > 0) floor *= median;
  }
  for (size_t c = 0; c < S; ++c) std_out.push_back(static_cast<float>(std::max(std[c], floor)));
}

}  // namespace

models::ModelSpec model_spec(const core::DemoSet& demos, const NormalizeOptions& normalize) {
  validate(normalize);
  models::ModelSpec spec;
  spec.observation_dim = demos.spec.observation_dim;
  spec.action_dim = demos.spec.action_dim;
  spec.task_param_dim = demos.spec.task_param_dim;
  // Normalisation from the training demos' states, measured once at start-up.
  measure(
      demos, normalize, static_cast<size_t>(spec.observation_dim),
      [](const core::Demo& d) -> const core::MatrixRF& { return d.observations; },
      spec.observation_mean, spec.observation_std);
  return spec;
}

models::ModelSpec model_spec(const core::DemoSet& demos, const nlohmann::json& config) {
  return model_spec(demos, normalize_options(config));
}

NormalizeOptions normalize_options(const nlohmann::json& config) {
  return config.contains("normalize") ? config.at("normalize").get<NormalizeOptions>()
                                      : NormalizeOptions{};
}

bool privileged_critic(const nlohmann::json& config) {
  return config.contains("critic") && config.at("critic").value("privileged", false);
}

models::ModelSpec critic_spec(const core::DemoSet& demos, const nlohmann::json& config) {
  models::ModelSpec spec = model_spec(demos, config);
  if (!privileged_critic(config)) return spec;
  const int F = demos.spec.feature_dim;
  if (F < 1)
    throw core::Error("", "critic.privileged",
                      "suite " + demos.spec.suite + " has no reward features to give the critic");
  // The features' own mean and std, floored as the observations' are.
  measure(
      demos, normalize_options(config), static_cast<size_t>(F),
      [](const core::Demo& d) -> const core::MatrixRF& { return d.features; },
      spec.observation_mean, spec.observation_std);
  spec.observation_dim += F;
  return spec;
}

double action_scale(const nlohmann::json& config) {
  if (!config.contains("actor") || !config.at("actor").contains("action_scale")) return 1.0;
  const double s = config.at("actor").at("action_scale").get<double>();
  if (!std::isfinite(s) || s < 1 || s > 10)
    throw core::Error(
        "", "actor.action_scale",
        "must be in [1, 10] (1: the env's action box), got " + core::format_number(s));
  return s;
}

models::ActionBounds policy_bounds(const envs::EnvSpec& spec, const nlohmann::json& config) {
  return action_bounds(spec, action_scale(config));
}

std::string arch(const nlohmann::json& config, const char* section) {
  return config.at(section).value("arch", std::string());
}
std::string sac_critic_arch(const nlohmann::json& config, const Method& m) {
  std::string c = arch(config, "critic");
  if (c.empty())
    throw core::Error("", "critic.arch", "method " + m.name + " (SAC) needs a critic architecture");
  return c;
}
nlohmann::json arch_options(const nlohmann::json& config, const char* section) {
  nlohmann::json options = config.at(section);
  options.erase("arch");
  // The framework's own keys of the section, not the architecture's.
  if (std::string(section) == "critic") options.erase("privileged");
  if (std::string(section) == "actor") options.erase("action_scale");
  return options;
}

void check_networks(const nlohmann::json& config, int observation_dim, int action_dim,
                    int task_param_dim, int feature_dim) {
  models::ModelSpec spec;
  spec.observation_dim = observation_dim;
  spec.action_dim = action_dim;
  spec.task_param_dim = task_param_dim;
  spec.observation_mean.assign(static_cast<size_t>(observation_dim), 0.0f);
  spec.observation_std.assign(static_cast<size_t>(observation_dim), 1.0f);
  auto& registry = models::Registry::global();
  const Method& m = method(config.at("method").get<std::string>());
  if (m.algorithm == "none") return;  // track: no networks to build
  action_scale(config);               // an Error naming actor.action_scale if out of range
  // Each section's errors name it: "actor.heads", not "heads".
  auto build = [&](const char* section, const auto& make) {
    const std::string name = arch(config, section);
    try {
      make(name, arch_options(config, section));
    } catch (const core::Error& e) {
      throw core::Error(e.file(),
                        e.field().empty() ? std::string(section) : section + ("." + e.field()),
                        "(" + name + ") " + e.message());
    } catch (const c10::Error& e) {
      throw core::Error("", section, name + ": cannot build: " + e.what_without_backtrace());
    } catch (const std::exception& e) {
      throw core::Error("", section, name + ": cannot build: " + e.what());
    }
  };
  build("actor", [&](const std::string& name, const nlohmann::json& options) {
    registry.make_actor(name, spec, options);
  });
  if (m.algorithm == "bc") return;
  sac_critic_arch(config, m);
  if (privileged_critic(config)) {
    if (feature_dim < 1)
      throw core::Error("", "critic.privileged",
                        "the suite has no reward features to give the critic");
    spec.observation_dim += feature_dim;
    spec.observation_mean.assign(static_cast<size_t>(spec.observation_dim), 0.0f);
    spec.observation_std.assign(static_cast<size_t>(spec.observation_dim), 1.0f);
  }
  build("critic", [&](const std::string& name, const nlohmann::json& options) {
    registry.make_critic(name, spec, options);
  });
}

std::shared_ptr<models::Actor> make_run_actor(const nlohmann::json& config,
                                              const core::DemoSet& demos) {
  return models::Registry::global().make_actor(arch(config, "actor"), model_spec(demos, config),
                                               arch_options(config, "actor"));
}

}  // namespace itorl::algos
