#include "envs/maze/maze_picture.h"

#include <algorithm>
#include <vector>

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
  // The title, then a legend of what is drawn, each line fitted to the picture's width.
  const double width = canvas.width() * 0.96;
  canvas.text_fitted({-h + 0.1, h + 1.1}, title, std::max(10.0, canvas.width() / 50.0), width);
  enum class Mark { kDot, kLine, kBox };
  struct Item {
    const char* label;
    core::Color color;
    Mark mark;
  };
  std::vector<Item> items = {{"demo states", core::colors::kGray, Mark::kDot}};
  if (path.rows() > 1) items.push_back({"agent", core::colors::kRed, Mark::kLine});
  items.push_back({"start", core::colors::kBlue, Mark::kDot});
  items.push_back({"goal", core::colors::kGreen, Mark::kDot});
  if (!env.obstacles().empty()) items.push_back({"obstacle", core::colors::kBrown, Mark::kBox});
  // Each item: a marker, its label, a gap; measured at one size, all shrunk alike to fit.
  const double base = std::max(9.0, canvas.width() / 60.0);
  double total = 0;
  for (const Item& it : items) total += base * 1.2 + 4 + canvas.text_width(it.label, base) + 16;
  const double f = total > width ? width / total : 1.0;
  const double unit = 1.0 / canvas.pixels_per_unit();  // world units per pixel
  double x = -h + 0.1;
  const double y = h + 0.3, mid = y + base * 0.35 * f * unit;
  for (const Item& it : items) {
    const double marker = base * 1.2 * f * unit;
    if (it.mark == Mark::kLine)
      canvas.line({x, mid}, {x + marker, mid}, it.color, 2.0);
    else if (it.mark == Mark::kBox)
      canvas.rect({x, y, x + marker, y + marker * 0.7}, it.color);
    else
      canvas.circle({x + marker / 2, mid}, base * 0.35 * f, it.color);
    x += marker + 4 * f * unit;
    canvas.text({x, y}, it.label, base * f);
    x += (canvas.text_width(it.label, base * f) + 16 * f) * unit;
  }
}

}  // namespace itorl::envs
