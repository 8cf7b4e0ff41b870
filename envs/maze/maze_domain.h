#pragma once
// The demo-navigation maze as a domain of envs::SuiteRegistry: its 8 suites
// maze/{single,multi}/{noobs,obs}/{coord,nocoord}, the presets, the "maze" config section.

#include "envs/registry.h"

namespace itorl::envs {

/// The maze domain (registered by SuiteRegistry::global()).
Domain maze_domain();

}  // namespace itorl::envs
