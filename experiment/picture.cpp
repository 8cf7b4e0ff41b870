#include "experiment/picture.h"

#include <cmath>

#include "core/canvas.h"
#include "core/error.h"

namespace itorl::experiment {

void save_picture(const envs::TaskSuite& suite, const envs::Env& env, const core::Demo& demo,
                  const core::MatrixRF& path, const std::string& title, int size,
                  const std::string& out) {
  if (size < 64 || size > 8192) throw core::Error("", "--size", "expected 64..8192 pixels");
  const core::Box world = suite.picture_world();
  const double aspect = (world.y1 - world.y0) / (world.x1 - world.x0);
  const int height = std::max(64, static_cast<int>(std::lround(size * aspect)));
  core::Canvas canvas(size, height, world);
  suite.draw(canvas, env, demo, path, title);
  canvas.save(out);
}

void append_features(const envs::Env& env, core::MatrixRF& path) {
  const Eigen::VectorXf f = env.features();
  if (path.rows() == 0) path.resize(0, f.size());
  path.conservativeResize(path.rows() + 1, Eigen::NoChange);
  path.row(path.rows() - 1) = f.transpose();
}

}  // namespace itorl::experiment
