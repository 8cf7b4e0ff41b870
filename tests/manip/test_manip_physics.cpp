// The manipulation domain's physics, held to what a robotics user relies on: a block left alone
// stays put, a grasped block survives a lift and a 30 cm carry within 2 mm, a stacked block stays
// on its base, a block pushed off the table ends the episode as a failure, so does touching
// clutter in grasp, and a world replays bit for bit.

#include <gtest/gtest.h>

#include <thread>

#include "core/error.h"
#include "envs/manip/manip_env.h"

using namespace itorl;
using envs::ManipEnv;
using envs::ManipOptions;
using envs::ManipWorld;

namespace {

const Eigen::Vector3d kStill(0, 0, 0);
constexpr double kS = 0.04;  // the default cube

// Index of object i's position in ManipWorld::state(): palm (3), two fingers (13 each), then 13
// per object.
size_t object_at(int i) { return static_cast<size_t>(3 + 13 * (2 + i)); }

envs::Task task(envs::ManipKind kind, std::vector<double> start, Eigen::Vector3d target,
                int object = 0, int time_limit = 200) {
  envs::Task t;
  t.info.start = std::move(start);
  envs::ManipGoal g;
  g.kind = kind;
  g.target = target;
  g.object = object;
  t.info.goal = envs::manip_goal_values(g);
  t.time_limit = time_limit;
  return t;
}

Eigen::VectorXf act(double x, double y, double z, double c) {
  Eigen::VectorXf a(4);
  a << static_cast<float>(x), static_cast<float>(y), static_cast<float>(z), static_cast<float>(c);
  return a;
}

}  // namespace

TEST(ManipPhysics, ABlockLeftAloneStaysPut) {
  ManipWorld w{ManipOptions{}};
  w.reset({0, 0, 0.2}, {{0.1, 0.1}, {-0.1, 0.2}, {0.0, -0.2}});
  std::vector<Eigen::Vector3d> at;
  for (int i = 0; i < 3; ++i) at.push_back(w.object(i));
  for (int t = 0; t < 100; ++t) w.advance(kStill, true);  // 5 s
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT((w.object(i) - at[static_cast<size_t>(i)]).norm(), 5e-4) << "object " << i;
    EXPECT_NEAR(w.object(i).z(), kS / 2, 1e-3);
    EXPECT_LT(w.object_speed(i), 1e-3);
  }
}

TEST(ManipPhysics, AGraspedBlockLiftsAndSurvivesA30cmCarryWithin2mm) {
  ManipWorld w{ManipOptions{}};
  w.reset({0.0, -0.15, ManipWorld::kPalmMinZ}, {{0.0, -0.15}, {0.15, 0.2}, {-0.15, 0.2}});
  for (int t = 0; t < 6; ++t) w.advance(kStill, false);  // close on it
  const Eigen::Vector3d held = w.object(0) - w.palm();
  EXPECT_LT(w.finger_offsets().maxCoeff(), 0.03) << "the fingers closed on the block";
  for (int t = 0; t < 5; ++t) w.advance({0, 0, 0.02}, false);   // lift 10 cm
  for (int t = 0; t < 15; ++t) w.advance({0, 0.02, 0}, false);  // carry 30 cm at 0.4 m/s
  for (int t = 0; t < 5; ++t) w.advance(kStill, false);
  EXPECT_NEAR(w.palm().y(), 0.15, 1e-9);
  EXPECT_GT(w.object(0).z(), 0.1);
  EXPECT_LT((w.object(0) - w.palm() - held).norm(), 0.002) << "slipped in the fingers";
  for (int t = 0; t < 10; ++t) w.advance(kStill, true);  // open: it drops
  EXPECT_LT(w.object(0).z(), kS);
}

TEST(ManipPhysics, AStackedBlockStaysOnItsBase) {
  ManipWorld w{ManipOptions{}};
  w.reset({0, 0, 0.25}, {{0.05, 0.1}, {-0.1, -0.2}, {0.15, -0.2}});
  std::vector<double> s = w.state();
  s[object_at(1)] = 0.05, s[object_at(1) + 1] = 0.1, s[object_at(1) + 2] = 1.5 * kS + 1e-4;
  w.set_state(s);
  for (int t = 0; t < 100; ++t) w.advance(kStill, true);
  const Eigen::Vector3d top = w.object(1), base = w.object(0);
  EXPECT_LT((top - base).head<2>().norm(), 1e-3);
  EXPECT_NEAR(top.z() - base.z(), kS, 1e-3);
  EXPECT_LT(w.object_speed(1), 1e-3);
}

TEST(ManipPhysics, ABlockPushedOffTheTableEndsTheEpisodeAsAFailure) {
  ManipEnv env{ManipOptions{}};
  // A collect task, so that touching a block is allowed: the closed fingers push block 0 (4 cm
  // from the +x edge) over it.
  env.reset(task(envs::ManipKind::kCollect, {0.15, 0.0, 0.12, 0.21, 0.0, -0.1, -0.2, -0.1, 0.2},
                 {-0.1, 0.0, 0.0}, -1),
            0);
  envs::StepResult r;
  for (int t = 0; t < 8 && !r.terminated; ++t) r = env.step(act(0, 0, -1, -1));  // down, closed
  ASSERT_FALSE(r.terminated);
  for (int t = 0; t < 40 && !r.terminated; ++t) r = env.step(act(1, 0, 0, -1));  // push +x
  EXPECT_TRUE(r.terminated);
  EXPECT_TRUE(r.info.failed);
  EXPECT_FALSE(r.info.success);
  EXPECT_EQ(r.reward, -env.options().reward);
  EXPECT_LT(env.world().object(0).z(), 0.0);
}

TEST(ManipPhysics, TouchingClutterDuringAGraspIsAFailure) {
  ManipEnv env{ManipOptions{}};
  // Grasp object 0; the palm starts over clutter object 1 and descends onto it.
  env.reset(task(envs::ManipKind::kGrasp, {0.1, 0.1, 0.12, -0.1, -0.1, 0.1, 0.1, 0.0, 0.25},
                 {0, 0, 0.12}, 0),
            0);
  envs::StepResult r;
  for (int t = 0; t < 10 && !r.terminated; ++t) r = env.step(act(0, 0, -1, -1));
  EXPECT_TRUE(r.terminated);
  EXPECT_TRUE(r.info.failed);
  EXPECT_EQ(r.reward, -env.options().reward);
}

TEST(ManipPhysics, AWorldReplaysBitForBitAndRestoresItsState) {
  const auto run = [](ManipWorld& w, int steps) {
    for (int t = 0; t < steps; ++t)
      w.advance({0.01 * std::sin(t), 0.01 * std::cos(0.7 * t), -0.005}, t % 9 < 4);
  };
  ManipWorld a{ManipOptions{}}, b{ManipOptions{}};
  for (ManipWorld* w : {&a, &b}) w->reset({0, 0, 0.1}, {{0.0, 0.0}, {0.08, 0.0}, {0.0, 0.1}});
  run(a, 30);
  run(b, 30);
  EXPECT_EQ(a.state(), b.state());
  // Restored into another world (on another thread: ODE's per-thread data), it goes on alike.
  const std::vector<double> mid = a.state();
  run(a, 20);
  std::vector<double> from_thread;
  std::thread([&] {
    ManipWorld c{ManipOptions{}};
    c.set_state(mid);
    run(c, 20);
    from_thread = c.state();
  }).join();
  EXPECT_EQ(from_thread, a.state());
}

TEST(ManipPhysics, ARestoredStateOfTheWrongWidthOrNotFiniteIsRefused) {
  ManipWorld w{ManipOptions{}};
  std::vector<double> s = w.state();
  s.pop_back();
  EXPECT_THROW(w.set_state(s), core::Error);
  s = w.state();
  s[5] = NAN;
  EXPECT_THROW(w.set_state(s), core::Error);
}
