#pragma once
// Table-top manipulation as a domain of envs::SuiteRegistry: manip/grasp, manip/stack,
// manip/collect and manip/multi, the presets, the "manip" config section.

#include "envs/registry.h"

namespace itorl::envs {

/// The manipulation domain (registered by SuiteRegistry::global()).
Domain manip_domain();

}  // namespace itorl::envs
