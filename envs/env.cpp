#include "envs/env.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace itorl::envs {

void validate(const EnvSpec& s, const std::string& what) {
  auto fail = [&](const char* field, const std::string& message) {
    throw core::Error("", std::string("spec.") + field, what + ": " + message);
  };
  if (s.observation_dim < 1) fail("observation_dim", "must be >= 1");
  if (s.action_dim < 1) fail("action_dim", "must be >= 1");
  if (s.feature_dim < 1) fail("feature_dim", "must be >= 1");
  if (s.task_param_dim < 0) fail("task_param_dim", "must be >= 0");
  const auto A = static_cast<size_t>(s.action_dim);
  if (s.action_low.size() != A || s.action_high.size() != A)
    fail("action_low", "action_low and action_high need action_dim = " + std::to_string(A) +
                           " values each, got " + std::to_string(s.action_low.size()) + " and " +
                           std::to_string(s.action_high.size()));
  for (size_t i = 0; i < A; ++i)
    if (!(std::isfinite(s.action_low[i]) && std::isfinite(s.action_high[i]) &&
          s.action_low[i] < s.action_high[i]))
      fail("action_low", "dimension " + std::to_string(i) + ": bounds must be finite, low < high");
  if (s.feature_names.size() != static_cast<size_t>(s.feature_dim))
    fail("feature_names", std::to_string(s.feature_names.size()) + " names for feature_dim " +
                              std::to_string(s.feature_dim));
  const bool word =
      !s.failure.empty() && std::all_of(s.failure.begin(), s.failure.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
      });
  if (!word) fail("failure", "\"" + s.failure + "\" is no word of [a-z0-9_]");
  for (const char* taken : {"success", "time_limit", "ended"})
    if (s.failure == taken)
      fail("failure", "\"" + s.failure + "\" is another outcome's word; name the failure");
}

bool same_spec(const EnvSpec& a, const EnvSpec& b) {
  return a.observation_dim == b.observation_dim && a.action_dim == b.action_dim &&
         a.feature_dim == b.feature_dim && a.task_param_dim == b.task_param_dim &&
         a.feature_names == b.feature_names && a.action_low == b.action_low &&
         a.action_high == b.action_high && a.failure == b.failure;
}

std::optional<std::vector<double>> Env::offset_start(const core::Demo& demo, double range,
                                                     core::Rng& rng) const {
  (void)demo, (void)range, (void)rng;
  throw core::Error("", "eval.start_offset",
                    "suite " + spec().name +
                        ": its envs have no agent position to offset (the maze's have); leave "
                        "the start offset at 0");
}

int episode_time_limit(const Task& task, double factor, int margin, int record_limit) {
  if (task.time_limit > 0) return task.time_limit;
  if (task.demo) return static_cast<int>(std::ceil(factor * task.demo->length())) + margin;
  return record_limit;
}

}  // namespace itorl::envs
