#include "envs/maze/maze_picture.h"

#include <algorithm>

namespace itorl::envs {

void draw_maze_picture(core::Canvas& canvas, const MazeEnv& env, const core::Demo& demo,
                       const core::MatrixRF& path, const std::string& title) {
  const double h = env.options().cells * env.options().cell_size / 2 + 0.5;
  canvas.clear();
  env.render(canvas);
  for (Eigen::Index t = 0; t < demo.features.rows(); ++t)
    canvas.circle({demo.features(t, 0), demo.features(t, 1)}, 2.5, core::colors::kGray);
  if (path.rows() > 1 && path.cols() >= 2) {
    std::vector<core::Point> points;
    for (Eigen::Index t = 0; t < path.rows(); ++t) points.push_back({path(t, 0), path(t, 1)});
    canvas.polyline(points, core::colors::kRed, 2.0);
  }
  canvas.circle({demo.task.start[0], demo.task.start[1]}, 5.0, core::colors::kBlue);
  canvas.circle({demo.task.goal[0], demo.task.goal[1]}, 5.0, core::colors::kGreen);
  canvas.text({-h + 0.1, h + 0.3}, title, std::max(10.0, canvas.width() / 50.0));
}

}  // namespace itorl::envs
