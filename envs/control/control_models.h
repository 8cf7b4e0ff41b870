#pragma once
// The MJCF models of the control domain, written for this project from Gymnasium v5's published
// facts (../shared/FACTS.md, "Reacher and Pusher"): the same bodies, geoms (their sizes and
// densities give the inertias), joints, damping, armature, gears, control ranges, timestep,
// integrator and collision sets. Frame skip and episode length belong to ControlEnv.

#include <string>

namespace itorl::envs {

/// Reacher: a planar two-link arm (links 0.1 m and 0.11 m to the fingertip) on hinges about z
/// with damping 1 and armature 1, joint 1 limited to ±3.0 rad, motors of gear 200 with controls
/// in [-1, 1]; a target on two slide joints (qpos 2 and 3: its x and y). Nothing collides.
/// Timestep 0.01 s, RK4. nq = nv = 4, nu = 2.
const std::string& reacher_mjcf();

/// Pusher: the 7-joint arm (shoulder pan, shoulder lift, upper-arm roll, elbow flex, forearm
/// roll, wrist flex, wrist roll) with Gymnasium's ranges, damping 1.0 on pan and lift and 0.1
/// elsewhere, armature 0.04, motors of gear 1 with controls in [-2, 2]; the object (a cylinder,
/// radius and half-height 0.05, density 0.01) on two damped slide joints (y first, then x); the
/// goal on two slide joints. Only the table plane, the object and the wrist's capsules collide,
/// with condim 1 (frictionless). Timestep 0.01 s, Euler, 20 solver iterations, no gravity.
/// nq = nv = 11, nu = 7.
const std::string& pusher_mjcf();

}  // namespace itorl::envs
