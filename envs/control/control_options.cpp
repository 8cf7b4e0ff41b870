#include "envs/control/control_options.h"

#include <cmath>
#include <string>

#include "core/error.h"

namespace itorl::envs {
namespace {
void require(bool ok, const char* key, const std::string& what, double value) {
  if (!ok)
    throw core::Error("", std::string("control.") + key,
                      "must be " + what + ", got " + core::format_number(value));
}
bool in(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }
}  // namespace

void validate(const ControlOptions& o) {
  require(in(o.reward, 0, 1e6), "reward", "in [0, 1e6]", o.reward);
  require(in(o.reacher_tolerance, 0.001, 0.2), "reacher_tolerance", "in [0.001, 0.2] m",
          o.reacher_tolerance);
  require(in(o.pusher_tolerance, 0.005, 0.3), "pusher_tolerance", "in [0.005, 0.3] m",
          o.pusher_tolerance);
  require(in(o.pusher_goal_range, 0, 0.2), "pusher_goal_range", "in [0, 0.2] m",
          o.pusher_goal_range);
  require(in(o.pusher_min_distance, 0, 0.3), "pusher_min_distance", "in [0, 0.3] m",
          o.pusher_min_distance);
  require(in(o.reacher_velocity_horizon, 0, 10), "reacher_velocity_horizon", "in [0, 10] s",
          o.reacher_velocity_horizon);
  require(in(o.perturbation.arm_noise, 0, 1), "perturbation.arm_noise", "in [0, 1] rad",
          o.perturbation.arm_noise);
  require(in(o.perturbation.object_noise, 0, 0.1), "perturbation.object_noise", "in [0, 0.1] m",
          o.perturbation.object_noise);
}

}  // namespace itorl::envs
