#pragma once
// The maze pictures of `itorl render`, drawn as the paper's figures: walls black, obstacles
// brown, the agent and its view red, demo states gray, start blue, goal green, a path in red.

#include <string>
#include <vector>

#include "core/canvas.h"
#include "core/demo.h"
#include "envs/maze_env.h"

namespace itorl::tools {

/// Draws `env` in its current state over `demo`, with `path` (agent positions; none drawn if
/// it has fewer than two) and a title line, and saves it as a size × size PNG or SVG.
void save_maze_picture(const envs::MazeEnv& env, const core::Demo& demo,
                       const std::vector<core::Point>& path, const std::string& title, int size,
                       const std::string& out);

}  // namespace itorl::tools
