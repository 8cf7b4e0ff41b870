#include "core/demo.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace itorl::core {

const std::vector<std::string>& split_names() {
  static const std::vector<std::string> names{kSplitTrain, kSplitNewDemo, kSplitNewMap};
  return names;
}

namespace {
// The row t in 0 .. T-1 of `rows` nearest to `x` (rows.cols() values), the first of equals.
int nearest_row(const MatrixRF& rows, Eigen::Index T, const float* x, double* squared_distance) {
  const Eigen::Index F = rows.cols();
  double best = std::numeric_limits<double>::infinity();
  Eigen::Index nearest = 0;
  for (Eigen::Index t = 0; t < T; ++t) {
    double d = 0;
    for (Eigen::Index f = 0; f < F; ++f) {
      const double diff = rows(t, f) - x[f];
      d += diff * diff;
    }
    if (d < best) {
      best = d;
      nearest = t;
    }
  }
  if (squared_distance) *squared_distance = best;
  return static_cast<int>(nearest);
}
}  // namespace

// Pairs (s_t, a_t) only: the final state has no action.
int nearest_step(const Demo& demo, const float* feature, double* squared_distance) {
  return nearest_row(demo.features, demo.actions.rows(), feature, squared_distance);
}

int nearest_observation(const Demo& demo, const float* observation, double* squared_distance) {
  return nearest_row(demo.observations, demo.actions.rows(), observation, squared_distance);
}

std::vector<int> DemoSet::indices(const std::string& split) const {
  std::vector<int> out;
  for (size_t i = 0; i < demos.size(); ++i)
    if (demos[i].task.split == split) out.push_back(static_cast<int>(i));
  return out;
}

namespace {

void check_matrix(const std::string& source, const std::string& field, const MatrixRF& m,
                  Eigen::Index rows, Eigen::Index cols, const std::string& what) {
  if (m.rows() != rows || m.cols() != cols)
    throw Error(source, field,
                "expected shape (" + std::to_string(rows) + ", " + std::to_string(cols) + ") " +
                    what + ", got (" + std::to_string(m.rows()) + ", " + std::to_string(m.cols()) +
                    ")");
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      if (!std::isfinite(m(r, c)))
        throw Error(source, field,
                    "non-finite value " + std::to_string(m(r, c)) + " at row " + std::to_string(r) +
                        ", column " + std::to_string(c));
}

}  // namespace

void DemoSet::validate(const std::string& source) const {
  if (spec.observation_dim <= 0 || spec.action_dim <= 0)
    throw Error(source, "spec", "observation and action dimensions must be positive");
  if (static_cast<int>(spec.feature_names.size()) != spec.feature_dim)
    throw Error(source, "feature_names",
                "expected " + std::to_string(spec.feature_dim) + " names, got " +
                    std::to_string(spec.feature_names.size()));
  for (const auto& name : spec.feature_names)
    if (name.empty() || name.find(',') != std::string::npos)
      throw Error(source, "feature_names",
                  "a name must be non-empty and contain no comma: '" + name + "'");
  const auto& splits = split_names();
  for (size_t i = 0; i < demos.size(); ++i) {
    const Demo& d = demos[i];
    const std::string ep = "episode_" + std::to_string(i);
    const Eigen::Index T = d.actions.rows();
    if (T < 1) throw Error(source, ep + "/actions", "a demo needs at least one step");
    check_matrix(source, ep + "/actions", d.actions, T, spec.action_dim, "(T, action_dim)");
    check_matrix(source, ep + "/observations", d.observations, T + 1, spec.observation_dim,
                 "(T+1, observation_dim)");
    check_matrix(source, ep + "/infos/features", d.features, T + 1, spec.feature_dim,
                 "(T+1, feature_dim)");
    // env_states: absent in every demo, or (T+1, E) with one E for the whole set.
    const Eigen::Index E = demos.front().env_states.cols();
    if (d.env_states.cols() != E || (E > 0 && d.env_states.rows() != T + 1))
      throw Error(source, ep + "/infos/env_states",
                  "expected shape (" + std::to_string(T + 1) + ", " + std::to_string(E) +
                      ") (T+1, the first episode's width; or none in every episode), got (" +
                      std::to_string(d.env_states.rows()) + ", " +
                      std::to_string(d.env_states.cols()) + ")");
    for (Eigen::Index r = 0; r < d.env_states.rows(); ++r)
      for (Eigen::Index c = 0; c < d.env_states.cols(); ++c)
        if (!std::isfinite(d.env_states(r, c)))
          throw Error(
              source, ep + "/infos/env_states",
              "non-finite value at row " + std::to_string(r) + ", column " + std::to_string(c));
    auto check_length = [&](size_t n, const std::string& field) {
      if (static_cast<Eigen::Index>(n) != T)
        throw Error(source, ep + "/" + field,
                    "expected " + std::to_string(T) + " entries (T), got " + std::to_string(n));
    };
    check_length(d.rewards.size(), "rewards");
    check_length(d.terminations.size(), "terminations");
    check_length(d.truncations.size(), "truncations");
    for (const auto* flags : {&d.terminations, &d.truncations})
      for (uint8_t f : *flags)
        if (f > 1)
          throw Error(source, ep + (flags == &d.terminations ? "/terminations" : "/truncations"),
                      "expected 0 or 1, got " + std::to_string(f));
    for (size_t t = 0; t < d.rewards.size(); ++t)
      if (!std::isfinite(d.rewards[t]))
        throw Error(source, ep + "/rewards", "non-finite value at row " + std::to_string(t));
    if (std::find(splits.begin(), splits.end(), d.task.split) == splits.end())
      throw Error(source, ep + "/split",
                  "unknown split '" + d.task.split + "' (expected train, new_demo or new_map)");
    if (static_cast<int>(d.task.task_param.size()) != spec.task_param_dim)
      throw Error(source, ep + "/task_param",
                  "expected " + std::to_string(spec.task_param_dim) +
                      " values (task_param_dim), got " + std::to_string(d.task.task_param.size()));
    for (float v : d.task.task_param)
      if (!std::isfinite(v)) throw Error(source, ep + "/task_param", "non-finite value");
    for (const auto* vec : {&d.task.start, &d.task.goal})
      for (double v : *vec)
        if (!std::isfinite(v))
          throw Error(source, ep + (vec == &d.task.start ? "/start" : "/goal"), "non-finite value");
  }
}

}  // namespace itorl::core
