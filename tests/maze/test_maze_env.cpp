#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "core/error.h"
#include "core/rng.h"
#include "envs/maze/maze_env.h"
#include "envs/maze/maze_expert.h"

using namespace itorl;
using envs::MazeEnv;
using envs::MazeOptions;
using envs::Task;

namespace {

Task task_at(uint64_t map_seed, Eigen::Vector2d start, Eigen::Vector2d goal,
             int time_limit = 1000) {
  Task t;
  t.info.map_seed = map_seed;
  t.info.start = {start.x(), start.y()};
  t.info.goal = {goal.x(), goal.y()};
  t.time_limit = time_limit;
  return t;
}

envs::Obstacle box(double x0, double y0, double x1, double y1) {
  return {{Eigen::Vector2d(x0, y0), Eigen::Vector2d(x1, y0), Eigen::Vector2d(x1, y1),
           Eigen::Vector2d(x0, y1)}};
}

MazeOptions options(double view, bool coordinates = true) {
  MazeOptions o;
  o.view_length = view;
  o.coordinates = coordinates;
  return o;
}

Eigen::VectorXf action(double x, double y) {
  return Eigen::Vector2f(static_cast<float>(x), static_cast<float>(y));
}

}  // namespace

TEST(MazeEnv, RaysAtCellCentresMatchTheWalls) {
  // l = 1.5 from a cell centre: a closed side reads 1 (half a cell), an open side the full 1.5.
  MazeEnv env(options(1.5));
  for (uint64_t seed : {1u, 2u, 3u}) {
    env.reset(task_at(seed, {0, 0}, {11, 11}), 0);
    const auto& m = env.layout();
    for (int c = 0; c < m.cell_count(); ++c) {
      const int cx = c % 12, cy = c / 12;
      const auto r = env.rays(m.cell_center(c));
      const bool up = cy < 11 && m.open_north(c), down = cy > 0 && m.open_north(c - 12);
      const bool right = cx < 11 && m.open_east(c), left = cx > 0 && m.open_east(c - 1);
      ASSERT_NEAR(r[0], up ? 1.5 : 1.0, 1e-5) << "cell " << c;
      ASSERT_NEAR(r[1], down ? 1.5 : 1.0, 1e-5);
      ASSERT_NEAR(r[2], left ? 1.5 : 1.0, 1e-5);
      ASSERT_NEAR(r[3], right ? 1.5 : 1.0, 1e-5);
    }
  }
}

TEST(MazeEnv, CentreSquareIsOpenInEveryDirection) {
  MazeEnv env(options(1.5));
  const auto obs = env.reset(task_at(4, {0, 0}, {11, 11}), 0);
  ASSERT_EQ(obs.size(), 10);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(obs[i], 1.5, 1e-5);
  for (int i = 4; i < 8; ++i) EXPECT_NEAR(obs[i], 1.5 * std::sqrt(2.0), 1e-5);  // diagonals l·√2
  EXPECT_EQ(obs[8], 0.0f);
  EXPECT_EQ(obs[9], 0.0f);
}

TEST(MazeEnv, RayStopsAtObstacle) {
  MazeEnv env(options(1.5));
  env.reset(task_at(4, {0, 0}, {11, 11}), 0);
  env.set_obstacles({box(0.5, -0.25, 1.0, 0.25), box(0.8, 0.8, 1.2, 1.2)});
  const auto r = env.rays({0, 0});
  EXPECT_NEAR(r[3], 0.5, 1e-5);                   // right
  EXPECT_NEAR(r[5], 0.8 * std::sqrt(2.0), 1e-5);  // up-right
  EXPECT_NEAR(r[2], 1.5, 1e-5);                   // left: open
  EXPECT_NEAR(env.observation()[3], 0.5, 1e-5);
}

TEST(MazeEnv, CrossingAWallTerminatesAsDead) {
  MazeEnv env(options(5));
  env.reset(task_at(8, {0, 0}, {11, 11}), 0);
  const auto& m = env.layout();
  int cell = -1;  // a cell whose north side is closed
  for (int c = 0; c < m.cell_count() && cell < 0; ++c)
    if (!m.is_center(c) && c / 12 < 11 && !m.open_north(c)) cell = c;
  ASSERT_GE(cell, 0);
  const Eigen::Vector2d centre = m.cell_center(cell);
  env.reset(task_at(8, centre, {11, 11}), 0);
  auto r = env.step(action(0, 0.6));
  EXPECT_FALSE(r.terminated);
  r = env.step(action(0, 0.6));  // y + 1.2 crosses the wall at y + 1
  EXPECT_TRUE(r.terminated);
  EXPECT_TRUE(r.info.failed);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.reward, -1.0);
  EXPECT_NEAR(env.position().y(), centre.y() + 0.6, 1e-6);  // stays before the wall (float action)
  EXPECT_THROW(env.step(action(0, 0)), core::Error);
}

TEST(MazeEnv, CrossingAnObstacleTerminatesAsDead) {
  MazeEnv env(options(5));
  env.reset(task_at(8, {0, 0}, {11, 11}), 0);
  env.set_obstacles({box(0.5, -0.3, 0.7, 0.3)});
  const auto r = env.step(action(1, 0));
  EXPECT_TRUE(r.terminated && r.info.failed);
}

TEST(MazeEnv, ActionsAreClipped) {
  MazeEnv env(options(5));
  env.reset(task_at(8, {0, 0}, {11, 11}), 0);
  env.step(action(7, -0.5));
  EXPECT_NEAR(env.position().x(), 1.0, 1e-9);
  EXPECT_NEAR(env.position().y(), -0.5, 1e-9);
}

TEST(MazeEnv, PointInsideACorridorNeverCollides) {
  MazeEnv env(options(5));
  core::Rng rng(3);
  for (uint64_t seed = 0; seed < 20; ++seed) {
    env.reset(task_at(seed, {0, 0}, {11, 11}), 0);
    const auto layout = env.layout();  // a copy: reset() below may regenerate the env's own
    for (int trial = 0; trial < 20; ++trial) {
      const int c = static_cast<int>(rng.below(144));
      const Eigen::Vector2d centre = layout.cell_center(c);
      auto inside = [&] {
        const double dx = rng.uniform(-0.95, 0.95), dy = rng.uniform(-0.95, 0.95);
        return Eigen::Vector2d(centre.x() + dx, centre.y() + dy);
      };
      Eigen::Vector2d p = inside();
      env.reset(task_at(seed, p, {100, 100}), 0);
      for (int k = 0; k < 10; ++k) {
        const Eigen::Vector2d q = inside();
        const Eigen::Vector2d half = (q - p) / 2;  // two moves of at most 0.95 per axis
        for (int s = 0; s < 2; ++s) {
          const auto r = env.step(half.cast<float>());
          ASSERT_FALSE(r.info.failed) << "seed " << seed << " cell " << c;
        }
        p = q;
      }
    }
  }
}

TEST(MazeEnv, ExpertPathNeverCollidesAndReachesTheGoal) {
  MazeEnv env(options(5));
  for (uint64_t seed = 0; seed < 30; ++seed) {
    env.reset(task_at(seed, {0, 0}, {11, 11}), 0);
    const auto& m = env.layout();
    const Eigen::Vector2d goal =
        m.cell_center(m.cell(static_cast<int>(seed % 12), 0)) + Eigen::Vector2d(0.3, -0.4);
    env.reset(task_at(seed, {0, 0}, goal), 0);
    const auto actions = envs::maze_expert_actions(m, {0, 0}, goal);
    bool success = false;
    for (const auto& a : actions) {
      ASSERT_LE(a.cwiseAbs().maxCoeff(), 1.0 + 1e-12);
      const auto r = env.step(a.cast<float>());
      ASSERT_FALSE(r.info.failed) << "seed " << seed;
      if (r.terminated) {
        success = r.info.success;
        break;
      }
    }
    EXPECT_TRUE(success) << "seed " << seed;
  }
}

TEST(MazeEnv, GoalGivesSuccessAndTimeLimitTruncates) {
  MazeEnv env(options(5));
  auto t = task_at(8, {0, 0}, {1.0, 0.0}, 3);
  env.reset(t, 0);
  auto r = env.step(action(0.6, 0));
  EXPECT_TRUE(r.terminated && r.info.success);
  EXPECT_EQ(r.reward, 1.0);

  t.info.goal = {-100, -100};
  env.reset(t, 0);
  env.step(action(0.1, 0));
  r = env.step(action(0.1, 0));
  EXPECT_FALSE(r.truncated);
  r = env.step(action(0.1, 0));
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
  EXPECT_EQ(r.reward, 0.0);
  EXPECT_EQ(env.steps(), 3);
}

TEST(MazeEnv, TimeLimitFollowsTheDemoLength) {
  MazeOptions o = options(5);
  MazeEnv env(o);
  core::Demo demo;
  demo.actions = core::MatrixRF::Zero(20, 2);
  auto t = task_at(8, {0, 0}, {11, 11}, 0);
  t.demo = &demo;
  env.reset(t, 0);
  EXPECT_EQ(env.time_limit(),
            static_cast<int>(std::ceil(o.time_limit_factor * 20)) + o.time_limit_margin);
}

TEST(MazeEnv, WithoutCoordinatesThePositionIsHiddenButIsTheFeature) {
  MazeEnv env(options(5, false));
  const auto obs = env.reset(task_at(8, {0.5, -0.25}, {11, 11}), 0);
  EXPECT_EQ(obs.size(), 8);
  EXPECT_EQ(env.spec().observation_dim, 8);
  EXPECT_EQ(env.features(), Eigen::Vector2f(0.5f, -0.25f));
}

TEST(MazeEnv, TaskParamIsGoalThenPassages) {
  MazeEnv env(options(5));
  env.reset(task_at(8, {0, 0}, {6, -3}), 0);
  const auto& w = env.task_param();
  ASSERT_EQ(static_cast<int>(w.size()), env.spec().task_param_dim);
  EXPECT_FLOAT_EQ(w[0], 0.5f);
  EXPECT_FLOAT_EQ(w[1], -0.25f);
  EXPECT_EQ(std::vector<float>(w.begin() + 2, w.end()), env.layout().passage_bits());
}

TEST(MazeEnv, ResetCostDoesNotGrowWithEpisodes) {
  // Box2D buffers every new proxy until the world steps; an env that never drained that buffer
  // paid O(resets) per reset (and leaked memory) over a long training run.
  MazeEnv env(options(5));
  auto t = task_at(0, {0, 0}, {11, 11});
  auto time_resets = [&](int n) {
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) {
      t.info.map_seed = static_cast<uint64_t>(i % 7);  // new walls on every reset
      env.reset(t, 0);
    }
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  const double first = time_resets(300);
  time_resets(3000);
  const double later = time_resets(300);
  EXPECT_LT(later, 4 * first + 0.005) << "first " << first << " s, later " << later << " s";
}

TEST(MazeEnv, TimeLimitFactorZeroGivesEveryEpisodeTheFixedMargin) {
  MazeOptions o = options(5);
  o.time_limit_factor = 0;  // the paper's fixed 50 steps
  o.time_limit_margin = 50;
  MazeEnv env(o);
  for (const int length : {4, 20, 120}) {
    core::Demo demo;
    demo.actions = core::MatrixRF::Zero(length, 2);
    auto t = task_at(8, {0, 0}, {11, 11}, 0);
    t.demo = &demo;
    env.reset(t, 0);
    EXPECT_EQ(env.time_limit(), 50) << "a demo of " << length << " steps";
  }
}

TEST(MazeEnv, InvalidOptionsAreRefusedWithTheirKey) {
  auto message = [](MazeOptions o) {
    try {
      MazeEnv env(o);
    } catch (const core::Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  MazeOptions o;
  o.obstacle.near_side = o.obstacle.far_side;  // a rectangle of no width
  EXPECT_NE(message(o).find("maze.obstacle.far_side"), std::string::npos) << message(o);
  o = {};
  o.obstacle.length_min = 0;
  EXPECT_NE(message(o).find("maze.obstacle.length_min"), std::string::npos);
  o = {};
  o.obstacle.probability = 1.5;
  EXPECT_NE(message(o).find("maze.obstacle.probability"), std::string::npos);
  o = {};
  o.time_limit_factor = NAN;
  EXPECT_NE(message(o).find("maze.time_limit_factor"), std::string::npos);
  o = {};
  o.time_limit_factor = 0;  // a fixed limit of 0 steps would end every episode at once
  o.time_limit_margin = 0;
  EXPECT_NE(message(o).find("maze.time_limit_margin"), std::string::npos) << message(o);
  o = {};
  o.record_time_limit = 0;
  EXPECT_NE(message(o).find("maze.record_time_limit"), std::string::npos);
  o = {};
  o.cells = 7;
  EXPECT_NE(message(o).find("maze.cells"), std::string::npos);
  EXPECT_EQ(message(MazeOptions{}), "(no error)");
}

TEST(MazeEnv, DegenerateObstacleIsRefused) {
  MazeEnv env(options(5));
  env.reset(task_at(8, {0, 0}, {11, 11}), 0);
  EXPECT_THROW(env.set_obstacles({box(0.5, 0.5, 0.5, 1.0)}), core::Error);
}

TEST(MazeEnv, MovesTooShortForFloatAreHarmless) {
  // A policy's action can be ~1e-9: Box2D (float) would see a zero-length ray and abort.
  MazeEnv env(options(5));
  env.reset(task_at(8, {0.3, 0.7}, {11, 11}), 0);
  const auto r = env.step(action(1e-9, -1e-10));
  EXPECT_FALSE(r.terminated);
  EXPECT_NEAR(env.position().x(), 0.3, 1e-6);
}

namespace {

// True if `p` is within `margin` of a wall, read from the layout's passages cell by cell (not
// from its wall segments): a closed edge of p's cell, or a grid corner near p where a closed
// edge ends (in a maze whose passages form a tree, only the centre square has corners without
// one).
bool near_a_wall_by_cells(const envs::MazeLayout& m, const Eigen::Vector2d& p, double margin) {
  const double s = m.cell_size(), h = m.half_extent();
  if (std::abs(p.x()) >= h - margin || std::abs(p.y()) >= h - margin) return true;
  const int cx = static_cast<int>(std::floor((p.x() + h) / s));
  const int cy = static_cast<int>(std::floor((p.y() + h) / s));
  const double u = p.x() + h - cx * s, v = p.y() + h - cy * s;  // within the cell, [0, s)
  const int n = m.cells();
  // Is the edge west of cell (i, j) closed? south of it?
  const auto west_closed = [&](int i, int j) {
    return i <= 0 || i >= n || j < 0 || j >= n || !m.open_east(m.cell(i - 1, j));
  };
  const auto south_closed = [&](int i, int j) {
    return j <= 0 || j >= n || i < 0 || i >= n || !m.open_north(m.cell(i, j - 1));
  };
  if (u < margin && west_closed(cx, cy)) return true;
  if (s - u < margin && west_closed(cx + 1, cy)) return true;
  if (v < margin && south_closed(cx, cy)) return true;
  if (s - v < margin && south_closed(cx, cy + 1)) return true;
  for (int i : {cx, cx + 1})
    for (int j : {cy, cy + 1}) {  // corner (i, j): the edges that meet there
      const Eigen::Vector2d corner(-h + i * s, -h + j * s);
      if ((p - corner).norm() >= margin) continue;
      if (west_closed(i, j) || west_closed(i, j - 1) || south_closed(i, j) ||
          south_closed(i - 1, j))
        return true;
    }
  return false;
}

}  // namespace

TEST(MazeEnv, OffsetStartsNeverLieOnAWallOrOutsideAndStayWithinTheirRange) {
  MazeEnv env(options(2.0));
  core::Rng rng(5);
  int accepted = 0, refused = 0;
  for (uint64_t map = 1; map <= 4; ++map) {
    const auto layout = envs::MazeLayout::generate(map, 12, 2.0);
    core::Demo demo;
    demo.task.map_seed = map;
    demo.features = core::MatrixRF::Zero(1, 2);
    demo.features << static_cast<float>(-3.0 + map), 1.0f;
    for (const double range : {0.5, 3.0, 14.0}) {
      for (int i = 0; i < 500; ++i) {
        core::Rng before = rng;
        const auto start = env.offset_start(demo, range, rng);
        // The same draw, repeated, to see where a refused start would have been.
        const double dx = before.uniform(-range, range), dy = before.uniform(-range, range);
        const Eigen::Vector2d p(demo.features(0, 0) + dx, demo.features(0, 1) + dy);
        if (!start) {
          EXPECT_TRUE(near_a_wall_by_cells(layout, p, envs::kStartWallMargin))
              << "refused a start clear of walls at " << p.transpose();
          ++refused;
          continue;
        }
        ASSERT_EQ(start->size(), 2u);
        const Eigen::Vector2d q((*start)[0], (*start)[1]);
        EXPECT_LT((q - p).norm(), 1e-12);
        EXPECT_LE((q - demo.features.row(0).transpose().cast<double>()).lpNorm<Eigen::Infinity>(),
                  range);
        EXPECT_FALSE(near_a_wall_by_cells(layout, q, envs::kStartWallMargin))
            << "map " << map << ": a start on a wall at " << q.transpose();
        ++accepted;
      }
    }
  }
  EXPECT_GT(accepted, 1000);
  EXPECT_GT(refused, 100);  // the range 14 reaches outside the world
  // A start is where the episode begins.
  core::Demo demo;
  demo.task.map_seed = 1;
  demo.task.goal = {6.0, 6.0};
  demo.features = core::MatrixRF::Zero(1, 2);
  std::optional<std::vector<double>> start;
  while (!(start = env.offset_start(demo, 1.0, rng))) {
  }
  Task t = task_at(1, {0, 0}, {6, 6});
  t.start = *start;
  env.reset(t, 1);
  EXPECT_DOUBLE_EQ(env.position().x(), (*start)[0]);
  EXPECT_DOUBLE_EQ(env.position().y(), (*start)[1]);
  EXPECT_THROW(env.offset_start(demo, -1.0, rng), core::Error);
}
