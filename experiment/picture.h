#pragma once
// The pictures of `itorl render`: a suite draws a demo and an agent's path (TaskSuite::draw);
// this saves them at the size asked for, keeping the suite's aspect.

#include <string>

#include "core/demo.h"
#include "envs/task_suite.h"

namespace itorl::experiment {

/// Draws `demo` with `env` in its current state and `path` (features per step) as `suite` draws
/// them, and saves a picture `size` pixels wide (its height from the suite's aspect) as PNG or
/// SVG. An Error names `--size` outside 64..8192.
void save_picture(const envs::TaskSuite& suite, const envs::Env& env, const core::Demo& demo,
                  const core::MatrixRF& path, const std::string& title, int size,
                  const std::string& out);

/// Appends env.features() as one row of `path`.
void append_features(const envs::Env& env, core::MatrixRF& path);

}  // namespace itorl::experiment
