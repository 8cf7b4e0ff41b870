#pragma once
// The control domain's registration: suites control/reacher and control/pusher, presets, the
// "control" config section.

#include "envs/registry.h"

namespace itorl::envs {

Domain control_domain();

}  // namespace itorl::envs
