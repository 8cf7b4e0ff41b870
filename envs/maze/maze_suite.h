#pragma once
// envs::MazeSuite: the 8 demo-navigation tasks maze/{single,multi}/{noobs,obs}/{coord,nocoord}.

#include "envs/maze/maze_env.h"
#include "envs/task_suite.h"

namespace itorl::envs {

class MazeSuite : public TaskSuite {
 public:
  /// `options.coordinates` and `options.obstacles` are taken from the name.
  MazeSuite(const SuiteOptions& suite, MazeOptions options);

  const std::string& name() const override { return suite_.name; }
  const EnvSpec& spec() const override { return spec_; }
  nlohmann::json env_options() const override { return options_; }
  std::unique_ptr<Env> make_env() const override;
  core::DemoSet generate(uint64_t seed, core::Progress* progress) const override;
  /// The maze's square, with a line above it for the title.
  core::Box picture_world() const override;
  /// The paper's figures: walls black, the episode's obstacles brown, the agent and its rays
  /// red, demo states gray, start blue, goal green, the path red.
  void draw(core::Canvas& canvas, const Env& env, const core::Demo& demo,
            const core::MatrixRF& path, const std::string& title) const override;

  const MazeOptions& options() const { return options_; }
  /// Records the expert on `layout` from `start` to `goal` (no obstacles); an Error if it
  /// fails to reach the goal, which would be a bug.
  core::Demo record_expert(MazeEnv& env, std::shared_ptr<const MazeLayout> layout,
                           const core::TaskInfo& task) const;

 private:
  SuiteOptions suite_;
  MazeOptions options_;
  EnvSpec spec_;
};

/// The cells goals may lie in: outside the centre square, at most `max_distance` passages from
/// it (0: no limit).
std::vector<int> goal_cells(const MazeLayout& layout, int max_distance);

/// Parses "maze/<single|multi>/<noobs|obs>/<coord|nocoord>"; false if it is not a maze name.
bool parse_maze_name(const std::string& name, bool* multi, bool* obstacles, bool* coordinates);

}  // namespace itorl::envs
