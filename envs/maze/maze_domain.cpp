#include "envs/maze/maze_domain.h"

#include "envs/maze/maze_suite.h"

namespace itorl::envs {

Domain maze_domain() {
  Domain d;
  d.name = "maze";
  d.description = "demo navigation in 2-D mazes, collisions through Box2D (paper Sec. 5.1)";
  for (const char* maps : {"single", "multi"})
    for (const char* obstacles : {"noobs", "obs"})
      for (const char* coords : {"coord", "nocoord"}) {
        SuiteEntry s;
        s.label = std::string(maps) + "/" + obstacles + "/" + coords;
        s.name = "maze/" + s.label;
        s.description = std::string(maps[0] == 's' ? "one map" : "many maps") + ", " +
                        (obstacles[1] == 'o' ? "no obstacles" : "obstacles on the demo's path") +
                        ", " + (coords[0] == 'c' ? "with" : "without") + " (x, y) observed";
        if (maps[0] == 'm') s.splits = {"seen", "new_demo", "new_map"};
        d.suites.push_back(s);
      }
  nlohmann::json defaults = MazeOptions{};
  defaults.erase("coordinates");  // from the suite name
  defaults.erase("obstacles");
  d.defaults = defaults;
  d.presets = {"paper", "medium", "small", "tiny"};
  d.preset = [](const std::string& name, const std::string& preset) {
    bool multi = false, obstacles = false, coordinates = false;
    parse_maze_name(name, &multi, &obstacles, &coordinates);
    nlohmann::json sizes;  // {maps, train per map, new_demo per map, new maps, demos per new map}
    if (preset == "paper") {
      // Paper App. D.1: one map with 290 demos (90 % train); 240 maps with 10 training demos
      // each plus held-out demos, and 10 new maps.
      sizes = multi ? nlohmann::json{240, 10, 2, 10, 10} : nlohmann::json{1, 261, 29, 0, 0};
    } else if (preset == "medium") {
      // Between the two for the multi-map tasks (issue 15's data factor: 12 → 48 → 240 maps),
      // with held-out sets of 96 new demos and 100 episodes on 10 new maps.
      sizes = multi ? nlohmann::json{48, 5, 2, 10, 10} : nlohmann::json{1, 130, 29, 0, 0};
    } else if (preset == "small") {
      sizes = multi ? nlohmann::json{12, 5, 1, 2, 5} : nlohmann::json{1, 45, 20, 0, 0};
    } else {  // tiny
      sizes = multi ? nlohmann::json{3, 3, 1, 1, 2} : nlohmann::json{1, 8, 2, 0, 0};
    }
    return nlohmann::json{
        {"suite",
         {{"maps", sizes[0]},
          {"train_demos_per_map", sizes[1]},
          {"new_demos_per_map", sizes[2]},
          {"new_maps", sizes[3]},
          {"new_map_demos", sizes[4]}}},
        // Paper App. D.1: view length 1.5 for the coordinate task without obstacles, else 5.
        {"maze", {{"view_length", (coordinates && !obstacles) ? 1.5 : 5.0}}},
        // The public reference's evaluation protocol: every episode starts U(±0.1) per axis
        // from its demo's start, off the lattice the demo was recorded on (0: exactly there).
        {"eval", {{"start_offset", 0.1}}}};
  };
  d.make = [](const SuiteOptions& suite, const nlohmann::json& section) {
    return std::make_unique<MazeSuite>(suite, section.get<MazeOptions>());
  };
  d.renamed_keys = {{"suite.goal_offset", "maze.goal_offset"},
                    {"suite.max_goal_distance", "maze.max_goal_distance"}};
  return d;
}

}  // namespace itorl::envs
