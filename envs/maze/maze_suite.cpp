#include "envs/maze/maze_suite.h"

#include <algorithm>
#include <climits>
#include <sstream>

#include "core/error.h"
#include "core/progress.h"
#include "core/rng.h"
#include "envs/maze/maze_expert.h"
#include "envs/maze/maze_picture.h"

namespace itorl::envs {

bool parse_maze_name(const std::string& name, bool* multi, bool* obstacles, bool* coordinates) {
  std::stringstream in(name);
  std::string part[5];
  int n = 0;
  while (n < 5 && std::getline(in, part[n], '/')) ++n;
  if (n != 4 || part[0] != "maze") return false;
  if (part[1] != "single" && part[1] != "multi") return false;
  if (part[2] != "noobs" && part[2] != "obs") return false;
  if (part[3] != "coord" && part[3] != "nocoord") return false;
  *multi = part[1] == "multi";
  *obstacles = part[2] == "obs";
  *coordinates = part[3] == "coord";
  return true;
}

std::vector<int> goal_cells(const MazeLayout& layout, int max_distance) {
  std::vector<int> nearest(static_cast<size_t>(layout.cell_count()), INT32_MAX);
  for (int c = 0; c < layout.cell_count(); ++c) {
    if (!layout.is_center(c)) continue;
    const auto d = layout.distances(c);
    for (size_t i = 0; i < d.size(); ++i)
      if (d[i] >= 0) nearest[i] = std::min(nearest[i], d[i]);
  }
  std::vector<int> out;
  for (int c = 0; c < layout.cell_count(); ++c)
    if (!layout.is_center(c) &&
        (max_distance <= 0 || nearest[static_cast<size_t>(c)] <= max_distance))
      out.push_back(c);
  return out;
}

MazeSuite::MazeSuite(const SuiteOptions& suite, MazeOptions options)
    : suite_(suite), options_(options) {
  bool multi = false;
  if (!parse_maze_name(suite.name, &multi, &options_.obstacles, &options_.coordinates))
    throw core::Error("", "suite.name", "not a maze suite: '" + suite.name + "'");
  validate(options_);
  envs::validate(suite);
  spec_ = maze_spec(options_, suite.name);
}

std::unique_ptr<Env> MazeSuite::make_env() const {
  return std::make_unique<MazeEnv>(options_, suite_.name);
}

core::Demo MazeSuite::record_expert(MazeEnv& env, std::shared_ptr<const MazeLayout> layout,
                                    const core::TaskInfo& task) const {
  env.set_layout(layout);
  Task t;
  t.info = task;
  core::Demo demo;
  demo.task = task;
  const Eigen::Vector2d start(task.start[0], task.start[1]), goal(task.goal[0], task.goal[1]);
  const auto actions = maze_expert_actions(*layout, start, goal);
  const int T = static_cast<int>(actions.size());
  demo.observations.resize(T + 1, spec_.observation_dim);
  demo.actions.resize(T, 2);
  demo.features.resize(T + 1, 2);
  demo.observations.row(0) = env.reset(t, 0).transpose();
  demo.features.row(0) = env.features().transpose();
  if (T > options_.record_time_limit)
    throw core::Error("", "maze.record_time_limit",
                      "the expert needs " + std::to_string(T) + " steps, more than the limit of " +
                          std::to_string(options_.record_time_limit));
  bool success = false;
  int t_end = 0;
  for (int i = 0; i < T; ++i) {
    const Eigen::VectorXf a = actions[static_cast<size_t>(i)].cast<float>();
    const StepResult r = env.step(a);
    demo.actions.row(i) = a.transpose();
    demo.observations.row(i + 1) = r.observation.transpose();
    demo.features.row(i + 1) = env.features().transpose();
    demo.rewards.push_back(r.reward);
    demo.terminations.push_back(r.terminated ? 1 : 0);
    demo.truncations.push_back(r.truncated ? 1 : 0);
    t_end = i + 1;
    if (r.terminated || r.truncated) {
      success = r.info.success;
      break;
    }
  }
  if (!success)
    throw core::Error("", "expert",
                      "the expert did not reach the goal on map seed " +
                          std::to_string(task.map_seed) + " (a bug: please report it)");
  // The goal may be reached before the last planned move (within goal_radius).
  demo.observations.conservativeResize(t_end + 1, Eigen::NoChange);
  demo.actions.conservativeResize(t_end, Eigen::NoChange);
  demo.features.conservativeResize(t_end + 1, Eigen::NoChange);
  return demo;
}

core::DemoSet MazeSuite::generate(uint64_t seed, core::Progress* progress) const {
  core::DemoSet set;
  set.spec = demo_set_spec(suite_.name, spec_, options_);

  MazeEnv env(options_, suite_.name);
  const core::Rng root(seed);
  const int maps = suite_.maps + suite_.new_maps;
  for (int m = 0; m < maps; ++m) {
    const bool new_map = m >= suite_.maps;
    // Streams: 1 for layouts, 2 for goals; each map its own sub-stream, so sizes can change
    // without changing the maps that remain.
    const uint64_t map_seed = root.split(1).split(static_cast<uint64_t>(m)).next();
    core::Rng goals = root.split(2).split(static_cast<uint64_t>(m));
    auto layout = std::make_shared<const MazeLayout>(
        MazeLayout::generate(map_seed, options_.cells, options_.cell_size));
    const std::vector<int> cells = goal_cells(*layout, options_.max_goal_distance);
    const int count =
        new_map ? suite_.new_map_demos : suite_.train_demos_per_map + suite_.new_demos_per_map;
    std::vector<int> order = cells;
    size_t next_cell = order.size();
    for (int i = 0; i < count; ++i) {
      if (next_cell == order.size()) {  // every cell once before any twice
        goals.shuffle(order);
        next_cell = 0;
      }
      const int cell = order[next_cell++];
      const Eigen::Vector2d goal =
          layout->cell_center(cell) +
          Eigen::Vector2d(goals.uniform(-options_.goal_offset, options_.goal_offset),
                          goals.uniform(-options_.goal_offset, options_.goal_offset));
      core::TaskInfo task;
      task.split = new_map
                       ? core::kSplitNewMap
                       : (i < suite_.train_demos_per_map ? core::kSplitTrain : core::kSplitNewDemo);
      task.map_id = m;
      task.map_seed = map_seed;
      task.start = {0.0, 0.0};
      task.goal = {goal.x(), goal.y()};
      task.task_param = maze_task_param(*layout, goal);
      set.demos.push_back(record_expert(env, layout, task));
      if (progress) progress->advance();
    }
  }
  return set;
}

core::Box MazeSuite::picture_world() const {
  const double h = options_.cells * options_.cell_size / 2 + 0.5;
  return {-h, -h, h, h + 1.8};  // room for the title and the legend
}

void MazeSuite::draw(core::Canvas& canvas, const Env& env, const core::Demo& demo,
                     const core::MatrixRF& path, const std::string& title) const {
  const auto* maze = dynamic_cast<const MazeEnv*>(&env);
  if (!maze) throw core::Error("", "draw", "a maze suite draws a maze env (one of make_env())");
  draw_maze_picture(canvas, *maze, demo, path, title);
}

}  // namespace itorl::envs
