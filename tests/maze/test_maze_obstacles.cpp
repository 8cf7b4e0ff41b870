#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/demo.h"
#include "core/error.h"
#include "core/rng.h"
#include "envs/maze/maze_env.h"
#include "envs/maze/maze_obstacles.h"
#include "envs/maze/maze_options.h"
#include "envs/maze/maze_suite.h"
#include "envs/registry.h"

using namespace itorl;

namespace {

core::DemoSet obstacle_demos() {
  envs::SuiteOptions s;
  s.name = "maze/multi/obs/coord";
  s.maps = 4;
  s.train_demos_per_map = 10;
  s.new_demos_per_map = 0;
  envs::MazeOptions o;
  return envs::MazeSuite(s, o).generate(1, nullptr);
}

// Distance from the obstacle to the demo's path (polyline through its positions), sampled.
double distance_to_path(const envs::Obstacle& o, const core::MatrixRF& path) {
  double best = INFINITY;
  for (Eigen::Index k = 0; k + 1 < path.rows(); ++k) {
    const Eigen::Vector2d a(path(k, 0), path(k, 1)), b(path(k + 1, 0), path(k + 1, 1));
    for (int i = 0; i <= 100; ++i) best = std::min(best, o.distance(a + (b - a) * (i / 100.0)));
  }
  return best;
}

}  // namespace

TEST(MazeObstacles, LieOnTheDemoPathAndNeverAtTheStart) {
  const core::DemoSet set = obstacle_demos();
  const auto suite = envs::make_suite(set.spec, "test");
  auto base = suite->make_env();
  auto& env = dynamic_cast<envs::MazeEnv&>(*base);
  int placed = 0, blocking = 0;
  for (const auto& demo : set.demos) {
    envs::Task t;
    t.info = demo.task;
    t.demo = &demo;
    for (uint64_t seed = 0; seed < 10; ++seed) {
      env.reset(t, seed);
      ASSERT_LE(env.obstacles().size(), 4u);
      const Eigen::Vector2d start(demo.task.start[0], demo.task.start[1]);
      for (const auto& o : env.obstacles()) {
        ++placed;
        const double d = distance_to_path(o, demo.features);
        EXPECT_LE(d, 0.35 + 1e-6);  // touches the path or runs beside it
        blocking += d == 0.0;
        EXPECT_GE(o.distance(start), 0.1);
        // Its centre is at least start_clearance - half its length from the demo's start.
        Eigen::Vector2d centre = Eigen::Vector2d::Zero();
        for (const auto& c : o.corners) centre += c / 4;
        EXPECT_GE((centre - start).norm(), 2.0 - 0.65 - 1e-9);
        const Eigen::Vector2d goal(demo.task.goal[0], demo.task.goal[1]);
        EXPECT_GE(o.distance(goal), 0.5);
      }
    }
  }
  EXPECT_GT(placed, 50);
  EXPECT_NEAR(static_cast<double>(blocking) / placed, 0.8, 0.1);  // block_probability
}

TEST(MazeObstacles, AreDrawnPerEpisodeSeedAndAbsentWithoutADemo) {
  const core::DemoSet set = obstacle_demos();
  const auto suite = envs::make_suite(set.spec, "test");
  auto base = suite->make_env();
  auto& env = dynamic_cast<envs::MazeEnv&>(*base);
  const core::Demo& demo = *std::max_element(
      set.demos.begin(), set.demos.end(), [](auto& a, auto& b) { return a.length() < b.length(); });
  envs::Task t;
  t.info = demo.task;
  t.demo = &demo;
  std::vector<size_t> counts;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    env.reset(t, seed);
    counts.push_back(env.obstacles().size());
    const auto first = env.obstacles();
    env.reset(t, seed);  // same seed, same obstacles
    ASSERT_EQ(first.size(), env.obstacles().size());
    for (size_t i = 0; i < first.size(); ++i)
      EXPECT_EQ(first[i].corners[0], env.obstacles()[i].corners[0]);
  }
  EXPECT_NE(*std::min_element(counts.begin(), counts.end()),
            *std::max_element(counts.begin(), counts.end()));
  t.demo = nullptr;  // recording the expert: no obstacles
  env.reset(t, 3);
  EXPECT_TRUE(env.obstacles().empty());
}

TEST(MazeObstacles, ReplayingTheDemoIntoABlockingObstacleFails) {
  const core::DemoSet set = obstacle_demos();
  const auto suite = envs::make_suite(set.spec, "test");
  auto base = suite->make_env();
  auto& env = dynamic_cast<envs::MazeEnv&>(*base);
  int blocked_episodes = 0;
  for (const auto& demo : set.demos) {
    envs::Task t;
    t.info = demo.task;
    t.demo = &demo;
    for (uint64_t seed = 0; seed < 5; ++seed) {
      env.reset(t, seed);
      bool blocked = false;
      for (const auto& o : env.obstacles())
        blocked = blocked || distance_to_path(o, demo.features) == 0.0;
      bool success = false;
      for (int k = 0; k < demo.length(); ++k) {
        const auto r = env.step(demo.actions.row(k).transpose());
        if (r.terminated || r.truncated) {
          success = r.info.success;
          break;
        }
      }
      if (blocked) {
        ++blocked_episodes;
        EXPECT_FALSE(success);
      } else {
        EXPECT_TRUE(success);
      }
    }
  }
  EXPECT_GT(blocked_episodes, 10);
}

TEST(MazeObstacles, NoObstacleSuitesHaveNone) {
  envs::SuiteOptions s;
  s.name = "maze/single/noobs/coord";
  s.train_demos_per_map = 5;
  s.new_demos_per_map = 0;
  const auto set = envs::MazeSuite(s, {}).generate(2, nullptr);
  envs::MazeEnv env(set.spec.env_options.get<envs::MazeOptions>());
  for (const auto& demo : set.demos) {
    envs::Task t;
    t.info = demo.task;
    t.demo = &demo;
    env.reset(t, 1);
    EXPECT_TRUE(env.obstacles().empty());
  }
}

namespace {

// Obstacles of an episode of `demo` starting at `start` (empty: the demo's start), seed `seed`.
std::vector<envs::Obstacle> episode_obstacles(envs::MazeEnv& env, const core::Demo& demo,
                                              std::vector<double> start, uint64_t seed) {
  envs::Task t;
  t.info = demo.task;
  t.demo = &demo;
  t.start = std::move(start);
  env.reset(t, seed);
  return env.obstacles();
}

bool contains_position(const envs::Obstacle& o, const core::MatrixRF& path, Eigen::Index k) {
  return o.contains(Eigen::Vector2d(path(k, 0), path(k, 1)));
}

}  // namespace

TEST(MazeObstacles, NoneLieOnTheDemoBeforeARandomStartOrWithinTheClearanceOfIt) {
  const core::DemoSet set = obstacle_demos();
  const auto suite = envs::make_suite(set.spec, "test");
  auto base = suite->make_env();
  auto& env = dynamic_cast<envs::MazeEnv&>(*base);
  core::Rng rng(7);
  int episodes = 0, placed = 0, near_start = 0;
  for (const auto& demo : set.demos) {
    for (int draw = 0; draw < 30; ++draw, ++episodes) {
      const auto k = static_cast<int>(rng.below(static_cast<uint64_t>(demo.length())));
      const std::vector<double> s = env.start_state(demo, k, 0.1, rng);  // the collector's draw
      const Eigen::Vector2d start(s[0], s[1]);
      ASSERT_EQ(envs::nearest_demo_step(demo.features, start), k);
      for (const auto& o : episode_obstacles(env, demo, s, rng.next())) {
        ++placed;
        EXPECT_GT(o.demo_step, k);  // placed ahead of the start along the demo
        const Eigen::Vector2d anchor(demo.features(o.demo_step, 0), demo.features(o.demo_step, 1));
        EXPECT_GE((anchor - start).cwiseAbs().maxCoeff(), 2.0);  // the clearance, larger axis
        for (Eigen::Index j = 0; j <= k; ++j)
          EXPECT_FALSE(contains_position(o, demo.features, j)) << "demo step " << j << " <= " << k;
        // At most far_side (1.001) beside an anchor 2 away on one axis: at least 0.999 away.
        EXPECT_GE(o.distance(start), 2.0 - 1.001 - 1e-9);
        near_start += o.distance(start) < 1.0;
      }
    }
  }
  EXPECT_GT(placed, episodes / 5);
  EXPECT_LT(static_cast<double>(near_start) / placed, 0.01);
}

TEST(MazeObstacles, SpanForwardFromTheirPointAsInTheReferenceOrCentredOnItByOption) {
  const core::DemoSet set = obstacle_demos();
  envs::MazeOptions options = set.spec.env_options.get<envs::MazeOptions>();
  for (const std::string extent : {"forward", "centred"}) {
    options.obstacle.extent = extent;
    envs::MazeEnv env(options);
    int blocking = 0, covered = 0;
    for (const auto& demo : set.demos)
      for (uint64_t seed = 0; seed < 10; ++seed)
        for (const auto& o : episode_obstacles(env, demo, {}, seed)) {
          int n = 0;
          for (Eigen::Index j = 0; j < demo.features.rows(); ++j)
            n += contains_position(o, demo.features, j);
          if (n == 0) continue;  // beside the path, not across it
          ++blocking;
          covered += n;
          // Forward: the one position after its point P; centred: P's neighbours on both sides.
          if (extent == "forward") {
            EXPECT_EQ(n, 1);
            EXPECT_TRUE(contains_position(o, demo.features, o.demo_step + 1));
          }
        }
    ASSERT_GT(blocking, 50) << extent;
    if (extent == "centred") {  // braced: EXPECT_* is an if/else of its own
      EXPECT_GT(static_cast<double>(covered) / blocking, 1.5);
    }
  }
}

TEST(MazeObstacles, AnUnknownExtentIsRefusedNamingTheKey) {
  envs::MazeOptions options;
  options.obstacle.extent = "backward";
  try {
    envs::validate(options);
    FAIL() << "accepted extent \"backward\"";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("maze.obstacle.extent"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("forward"), std::string::npos) << e.what();
  }
}

// Evaluation starts at the demo's first state. There the episode-start rule (issue 16) changes
// nothing: with extent "centred", every corner of every obstacle of 40 demos × 20 seeds hashes to
// the digest of the placement before the rule (commit ffdcb6c), so committed evaluations reproduce.
TEST(MazeObstacles, EvaluationEpisodesKeepTheObstaclesTheyHadBeforeTheEpisodeStartRule) {
  const core::DemoSet set = obstacle_demos();
  envs::MazeOptions options = set.spec.env_options.get<envs::MazeOptions>();
  options.obstacle.extent = "centred";
  envs::MazeEnv env(options);
  uint64_t digest = 1469598103934665603ull;  // FNV-1a over the corners rounded to 1e-9
  int count = 0;
  for (const auto& demo : set.demos)
    for (uint64_t seed = 0; seed < 20; ++seed)
      for (const auto& o : episode_obstacles(env, demo, {}, seed)) {
        ++count;
        for (const auto& c : o.corners)
          for (double v : {c.x(), c.y()}) {
            const auto q = static_cast<uint64_t>(std::llround(v * 1e9));
            for (int b = 0; b < 8; ++b)
              digest = (digest ^ ((q >> (8 * b)) & 0xff)) * 1099511628211ull;
          }
      }
  EXPECT_EQ(count, 511);
  EXPECT_EQ(digest, 1258517813992948651ull);
}
