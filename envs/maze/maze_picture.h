#pragma once
// The maze pictures of `itorl render`, drawn as the paper's figures: walls black, obstacles
// brown, the agent and its view red, demo states gray, start blue, goal green, a path in red.

#include <string>

#include "core/canvas.h"
#include "core/demo.h"
#include "envs/maze/maze_env.h"

namespace itorl::envs {

/// Draws `env` in its current state over `demo`, with `path` (agent positions (N, 2); none drawn
/// below two rows) and a title line, onto `canvas` (spanning MazeSuite::picture_world()).
void draw_maze_picture(core::Canvas& canvas, const MazeEnv& env, const core::Demo& demo,
                       const core::MatrixRF& path, const std::string& title);

}  // namespace itorl::envs
