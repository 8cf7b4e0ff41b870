#include "envs/manip/manip_options.h"

#include <cmath>
#include <string>

#include "core/error.h"
#include "envs/manip/manip_world.h"

namespace itorl::envs {
namespace {
void require(bool ok, const char* key, const std::string& what, double value) {
  if (!ok)
    throw core::Error("", std::string("manip.") + key,
                      "must be " + what + ", got " + core::format_number(value));
}
bool positive(double v) { return std::isfinite(v) && v > 0; }
bool in(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }
}  // namespace

void validate(const ManipOptions& o) {
  require(in(o.table_x, 0.2, 5), "table_x", "in [0.2, 5] m", o.table_x);
  require(in(o.table_y, 0.2, 5), "table_y", "in [0.2, 5] m", o.table_y);
  require(o.objects >= 3 && o.objects <= kManipMaxObjects, "objects",
          "in [3, " + std::to_string(kManipMaxObjects) + "] (stacking needs 3)", o.objects);
  require(in(o.object_size, 0.02, 0.06), "object_size",
          "in [0.02, 0.06] m (the open fingers span 8 cm)", o.object_size);
  require(in(o.object_mass, 0.01, 1), "object_mass", "in [0.01, 1] kg", o.object_mass);
  require(in(o.friction, 0.05, 5), "friction", "in [0.05, 5]", o.friction);
  require(in(o.object_friction, 0, 5), "object_friction", "in [0, 5]", o.object_friction);
  require(in(o.finger_force, 0.5, 200), "finger_force", "in [0.5, 200] N", o.finger_force);
  require(in(o.finger_speed, 0.01, 1), "finger_speed", "in [0.01, 1] m/s", o.finger_speed);
  require(in(o.step, 0.001, 0.05), "step", "in [0.001, 0.05] m", o.step);
  require(in(o.control_period, 0.005, 0.5), "control_period", "in [0.005, 0.5] s",
          o.control_period);
  require(o.substeps >= 1 && o.substeps <= 100, "substeps", "in [1, 100]", o.substeps);
  // FACTS.md: 0.01 s steps held a grasp, 0.02 s did not.
  require(o.control_period / o.substeps <= 0.0100001, "substeps",
          "enough that a physics step is at most 0.01 s (control_period / substeps)", o.substeps);
  require(in(o.hover, 0.08, 0.3), "hover", "in [0.08, 0.3] m", o.hover);
  // Low enough that the carried cube's bottom is 5 mm below the clutter's tops.
  const double carry_max = ManipWorld::kGraspHeight + 1.5 * o.object_size - 0.005;
  require(in(o.blocked_carry, ManipWorld::kPalmMinZ, carry_max), "blocked_carry",
          "in [" + core::format_number(ManipWorld::kPalmMinZ) + " m (the palm's lowest), " +
              core::format_number(carry_max) +
              " m (the carried cube's bottom below the clutter's tops)]",
          o.blocked_carry);
  require(in(o.reward, 0, 1e6), "reward", "in [0, 1e6]", o.reward);
  require(in(o.target_tolerance, 0.001, 0.2), "target_tolerance", "in [0.001, 0.2] m",
          o.target_tolerance);
  require(in(o.stack_tolerance, 0.001, 0.05), "stack_tolerance", "in [0.001, 0.05] m",
          o.stack_tolerance);
  require(in(o.area_half, o.object_size, 0.2), "area_half", "in [object_size, 0.2] m", o.area_half);
  require(positive(o.time_limit_factor) && o.time_limit_factor <= 100, "time_limit_factor",
          "in (0, 100]", o.time_limit_factor);
  require(o.time_limit_margin >= 0 && o.time_limit_margin <= 100000, "time_limit_margin",
          "in [0, 100000]", o.time_limit_margin);
  require(o.record_time_limit >= 1 && o.record_time_limit <= 1000000, "record_time_limit",
          "in [1, 1e6]", o.record_time_limit);
  const ManipPerturbation& p = o.perturbation;
  require(in(p.object_noise, 0, 0.1), "perturbation.object_noise", "in [0, 0.1] m", p.object_noise);
  require(in(p.clutter_move, 0, 1), "perturbation.clutter_move", "in [0, 1]", p.clutter_move);
  require(in(p.clutter_distance, 0, 0.3), "perturbation.clutter_distance", "in [0, 0.3] m",
          p.clutter_distance);
  require(in(p.block_path, 0, 1), "perturbation.block_path", "in [0, 1]", p.block_path);
}

}  // namespace itorl::envs
