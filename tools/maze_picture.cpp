#include "tools/maze_picture.h"

#include <algorithm>

namespace itorl::tools {

void save_maze_picture(const envs::MazeEnv& env, const core::Demo& demo,
                       const std::vector<core::Point>& path, const std::string& title, int size,
                       const std::string& out) {
  const double h = env.layout().half_extent() + 0.5;
  core::Canvas canvas(size, size, {-h, -h, h, h + 1.0});  // room for the title
  canvas.clear();
  env.render(canvas);
  for (Eigen::Index t = 0; t < demo.features.rows(); ++t)
    canvas.circle({demo.features(t, 0), demo.features(t, 1)}, 2.5, core::colors::kGray);
  if (path.size() > 1) canvas.polyline(path, core::colors::kRed, 2.0);
  canvas.circle({demo.task.start[0], demo.task.start[1]}, 5.0, core::colors::kBlue);
  canvas.circle({demo.task.goal[0], demo.task.goal[1]}, 5.0, core::colors::kGreen);
  canvas.text({-h + 0.1, h + 0.3}, title, std::max(10.0, size / 50.0));
  canvas.save(out);
}

}  // namespace itorl::tools
