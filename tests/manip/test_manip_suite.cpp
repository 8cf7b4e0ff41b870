// The manipulation suites: every scripted expert succeeds on at least 95 % of the tasks drawn,
// generation is a pure function of the seed and reports the experts' rates, the multi suite mixes
// the three tasks with one state size, the world at execution differs from the demo's, and
// grasp_blocked's execution blocks the demo's carry path.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "core/error.h"
#include "core/rng.h"
#include "envs/manip/manip_expert.h"
#include "envs/manip/manip_suite.h"
#include "envs/registry.h"
#include "envs/vec_env.h"
#include "tests/test_support.h"

using namespace itorl;
using envs::ManipKind;

namespace {

envs::ManipSuite suite(const std::string& name, int train = 3, int held_out = 2) {
  envs::SuiteOptions o;
  o.name = name;
  o.maps = 1;
  o.train_demos_per_map = train;
  o.new_demos_per_map = held_out;
  return envs::ManipSuite(o, envs::ManipOptions{});
}

}  // namespace

TEST(ManipSuite, EveryExpertSucceedsOnAtLeast95PercentOfItsTasks) {
  for (const char* name : {"manip/multi", envs::kManipGraspBlocked}) {
    const auto s = suite(name);
    envs::ManipEnv env(envs::ManipOptions{}, s.name());
    for (const ManipKind kind : s.kinds()) {
      core::Rng rng(7 + static_cast<uint64_t>(kind));
      const int tasks = 40;
      int ok = 0, steps = 0;
      for (int i = 0; i < tasks; ++i) {
        core::Demo demo;
        if (s.record_expert(env, s.draw_task(kind, rng), &demo)) {
          ++ok;
          steps += demo.length();
        }
      }
      EXPECT_GE(ok, 38) << name << " " << envs::manip_kind_name(kind) << ": " << ok << " of "
                        << tasks;
      if (ok > 0)
        std::printf("%s %s expert: %d of %d, %.0f steps on average\n", name,
                    envs::manip_kind_name(kind), ok, tasks, static_cast<double>(steps) / ok);
    }
  }
}

TEST(ManipSuite, GenerationIsAPureFunctionOfTheSeedAndReportsTheExpertsRates) {
  const auto s = suite("manip/grasp");
  const core::DemoSet a = s.generate(3, nullptr), b = s.generate(3, nullptr),
                      c = s.generate(4, nullptr);
  ASSERT_EQ(a.demos.size(), 5u);
  EXPECT_EQ(a.indices(core::kSplitTrain).size(), 3u);
  EXPECT_EQ(a.indices(core::kSplitNewDemo).size(), 2u);
  for (size_t i = 0; i < a.demos.size(); ++i) {
    EXPECT_EQ(a.demos[i].observations, b.demos[i].observations);
    EXPECT_EQ(a.demos[i].env_states, b.demos[i].env_states);
  }
  EXPECT_NE(a.demos[0].task.start, c.demos[0].task.start);
  ASSERT_EQ(a.notes.size(), 1u);
  EXPECT_NE(a.notes[0].find("grasp expert"), std::string::npos) << a.notes[0];
  a.validate("generated");
  // Every demo starts with the fingers open and carries its world state at every step.
  for (const core::Demo& d : a.demos) {
    EXPECT_EQ(d.env_states.rows(), d.length() + 1);
    EXPECT_NEAR(d.observations(0, 12), envs::ManipWorld::kFingerOpen, 1e-6);
  }
}

TEST(ManipSuite, MultiMixesTheThreeTasksWithOneStateSize) {
  const auto multi = suite("manip/multi", 6, 3), grasp = suite("manip/grasp");
  EXPECT_TRUE(envs::same_spec(multi.spec(), grasp.spec()));
  const core::DemoSet set = multi.generate(1, nullptr);
  int kinds[3] = {0, 0, 0};
  for (const int i : set.indices(core::kSplitTrain))
    ++kinds[static_cast<int>(envs::manip_goal(set.demos[static_cast<size_t>(i)].task, 3).kind)];
  EXPECT_EQ(kinds[0], 2);
  EXPECT_EQ(kinds[1], 2);
  EXPECT_EQ(kinds[2], 2);
  EXPECT_EQ(set.notes.size(), 3u);
}

TEST(ManipSuite, TheWorldAtExecutionDiffersFromTheDemosAndIsDrawnFromTheSeed) {
  const auto s = suite("manip/grasp");
  const core::DemoSet set = s.generate(5, nullptr);
  const core::Demo& demo = set.demos[0];
  envs::ManipEnv env(envs::ManipOptions{}, s.name());
  envs::Task recorded;
  recorded.info = demo.task;
  const Eigen::VectorXf as_recorded = env.reset(recorded, 1);
  EXPECT_LT((as_recorded - demo.observations.row(0).transpose()).cwiseAbs().maxCoeff(), 1e-6);
  envs::Task executed = recorded;
  executed.demo = &demo;
  const Eigen::VectorXf a = env.reset(executed, 1), b = env.reset(executed, 1),
                        c = env.reset(executed, 2);
  EXPECT_EQ(a, b);
  EXPECT_GT((a - as_recorded).cwiseAbs().maxCoeff(), 1e-4) << "objects were not displaced";
  EXPECT_GT((a - c).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_EQ(a.head<3>(), as_recorded.head<3>()) << "the palm starts where the demo's did";
}

TEST(ManipSuite, BadOptionsAndTasksAreRefusedNamingTheKey) {
  // One option set wrong: validate() refuses it, naming `key`.
  const auto expect_refused = [](const auto& set, const std::string& key) {
    envs::ManipOptions o;
    set(o);
    try {
      envs::validate(o);
      ADD_FAILURE() << key << " was accepted";
    } catch (const core::Error& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  expect_refused([](envs::ManipOptions& o) { o.step = 0.5; }, "manip.step");
  // Below the palm's lowest, and so high that the carried cube clears the clutter.
  expect_refused([](envs::ManipOptions& o) { o.blocked_carry = 0.04; }, "manip.blocked_carry");
  expect_refused([](envs::ManipOptions& o) { o.blocked_carry = 0.12; }, "manip.blocked_carry");
  expect_refused([](envs::ManipOptions& o) { o.perturbation.block_path = 1.5; },
                 "manip.perturbation.block_path");
  envs::ManipEnv env{envs::ManipOptions{}};
  envs::Task t;
  t.info.start = {0, 0, 0.1};
  t.info.goal = {0, 0, 0.1, 0, 0};
  EXPECT_THROW(env.reset(t, 0), core::Error);  // a start without the objects
  t.info.start = {0, 0, 0.1, 0.1, 0.1, -0.1, -0.1, 0.1, -0.1};
  t.info.goal = {0, 0, 0.1, 7, 0};
  EXPECT_THROW(env.reset(t, 0), core::Error);  // an unknown kind
}

TEST(ManipSuite, TheDomainIsRegisteredWithItsSuitesAndPresets) {
  for (const char* name :
       {"manip/grasp", "manip/grasp_blocked", "manip/stack", "manip/collect", "manip/multi"}) {
    EXPECT_TRUE(envs::is_suite(name)) << name;
    const auto paper = envs::suite_preset(name, "paper");
    EXPECT_EQ(paper["suite"]["train_demos_per_map"], 60) << name;
    EXPECT_EQ(paper["suite"]["new_demos_per_map"], 240) << name;
  }
  const auto s = envs::make_preset_suite("manip/stack", "tiny");
  EXPECT_EQ(s->spec().action_dim, 4);
  EXPECT_EQ(s->spec().observation_dim, 14);
}

// train.start_noise perturbs a training start as execution perturbs every evaluation start (the
// paper's App. C.2): at the demo's first step the objects move as reset() moves them, later only
// where it is physically consistent, so a lifted cube stays in the fingers.
TEST(ManipSuite, TrainingStartsArePerturbedAsExecutionIsAndAHeldCubeStaysHeld) {
  const auto s = suite("manip/grasp");
  const core::DemoSet set = s.generate(5, nullptr);
  const core::Demo& demo = set.demos[0];
  const envs::ManipOptions o;
  envs::ManipEnv env(o, s.name());
  const int target = envs::manip_goal(demo.task, 3).object;
  const auto row = [&](int k) { return itorl::testing::env_state(demo, k); };
  core::Rng rng(3);
  EXPECT_EQ(env.start_state(demo, 0, 0.0, rng), row(0));

  // Step 0: the target's displacement has the execution's spread (N(0, σ²) on x, σ = 1 cm).
  envs::Task executed;
  executed.info = demo.task;
  executed.demo = &demo;
  double train_sq = 0, exec_sq = 0;
  const int draws = 400;
  for (int i = 0; i < draws; ++i) {
    envs::Task t;
    t.info = demo.task;
    t.demo = &demo;
    t.start = env.start_state(demo, 0, envs::kStartNoiseUnit, rng);
    const float x = env.reset(t, 0)[3 + 3 * target];
    train_sq += std::pow(x - demo.observations(0, 3 + 3 * target), 2);
    const float y = env.reset(executed, static_cast<uint64_t>(i))[3 + 3 * target];
    exec_sq += std::pow(y - demo.observations(0, 3 + 3 * target), 2);
    EXPECT_EQ(t.start[0], row(0)[0]) << "the palm starts where the demo's did";
  }
  const double train_sd = std::sqrt(train_sq / draws), exec_sd = std::sqrt(exec_sq / draws);
  EXPECT_NEAR(train_sd, o.perturbation.object_noise, 0.0015);
  EXPECT_NEAR(train_sd, exec_sd, 0.002);
  // Twice the noise, twice the spread.
  double twice_sq = 0;
  for (int i = 0; i < draws; ++i) {
    const auto st = env.start_state(demo, 0, 2 * envs::kStartNoiseUnit, rng);
    twice_sq += std::pow(st[3 + 13 * (2 + target)] - row(0)[3 + 13 * (2 + target)], 2);
  }
  EXPECT_NEAR(std::sqrt(twice_sq / draws), 2 * o.perturbation.object_noise, 0.003);

  // A step where the target is in the air: it stays exactly as the demo has it, with the palm
  // and the fingers.
  int lifted = -1;
  for (int k = 0; k < demo.length() && lifted < 0; ++k)
    if (demo.observations(k, 3 + 3 * target + 2) > 1.5 * o.object_size) lifted = k;
  ASSERT_GE(lifted, 0) << "the grasp demo never lifts its target";
  const std::vector<double> exact = row(lifted);
  for (int i = 0; i < 50; ++i) {
    const auto st = env.start_state(demo, lifted, envs::kStartNoiseUnit, rng);
    for (int k = 0; k < 3 + 13 * 2; ++k) ASSERT_EQ(st[k], exact[k]) << "gripper value " << k;
    const int at = 3 + 13 * (2 + target);
    for (int k = at; k < at + 13; ++k) ASSERT_EQ(st[k], exact[k]) << "held cube value " << k;
  }
}

TEST(ManipSuite, AStackedCubeAndTheOneUnderItStayWhereTheDemoHasThem) {
  const auto s = suite("manip/stack");
  const core::DemoSet set = s.generate(5, nullptr);
  const core::Demo& demo = set.demos[0];
  envs::ManipEnv env(envs::ManipOptions{}, s.name());
  const int last = demo.length();  // the end: object 2 on 1 on 0, the gripper gone up
  const std::vector<double> exact = itorl::testing::env_state(demo, last);
  core::Rng rng(4);
  for (int i = 0; i < 50; ++i)
    ASSERT_EQ(env.start_state(demo, last, envs::kStartNoiseUnit, rng), exact);
}

// ODE's default step threading is one process-wide implementation: two worlds stepped at once on
// two threads corrupted its job list (an ODE assertion ended the process). Each world now steps
// on its own: envs on a thread pool give what they give stepped one by one.
TEST(ManipSuite, EnvsSteppedTogetherOnTwoThreadsGiveWhatTheyGiveAlone) {
  const auto s = suite("manip/grasp", 8, 0);
  const core::DemoSet demos = s.generate(5, nullptr);
  const int n = 12, steps = 150;
  core::Rng rng(3);
  std::vector<core::MatrixRF> actions;
  for (int k = 0; k < steps; ++k) {
    core::MatrixRF a(n, 4);
    for (Eigen::Index i = 0; i < a.size(); ++i)
      a.data()[i] = static_cast<float>(rng.uniform(-1, 1));
    actions.push_back(a);
  }
  const auto trace = [&](int threads) {
    std::vector<std::unique_ptr<envs::Env>> list;
    for (int i = 0; i < n; ++i) list.push_back(s.make_env());
    envs::VecEnv vec(std::move(list), 11, threads);
    std::vector<envs::Task> tasks(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      tasks[static_cast<size_t>(i)].info = demos.demos[static_cast<size_t>(i % 8)].task;
      tasks[static_cast<size_t>(i)].time_limit = steps + 1;  // no episode ends by its limit
    }
    vec.reset_all(tasks);
    std::vector<float> out;
    std::vector<bool> done(static_cast<size_t>(n), false);
    for (int k = 0; k < steps; ++k) {
      const auto results = vec.step(actions[static_cast<size_t>(k)]);
      for (int i = 0; i < n; ++i) {
        const auto& r = results[static_cast<size_t>(i)];
        out.insert(out.end(), r.observation.data(), r.observation.data() + r.observation.size());
        if (r.terminated || r.truncated) vec.reset(i, tasks[static_cast<size_t>(i)]);
      }
    }
    return out;
  };
  const std::vector<float> alone = trace(1);
  EXPECT_EQ(trace(2), alone);
}

namespace {

/// Plays `demo`'s actions blind in the world `env` was reset to; true on success.
bool replay(envs::ManipEnv& env, const core::Demo& demo, bool* failed) {
  *failed = false;
  for (int k = 0; k < demo.length(); ++k) {
    const envs::StepResult r = env.step(demo.actions.row(k).transpose());
    if (r.terminated || r.truncated) {
      *failed = r.info.failed;
      return r.info.success;
    }
  }
  return false;
}

/// The scripted expert, planning from the world `env` was reset to; true on success.
bool replan(envs::ManipEnv& env) {
  envs::ManipExpert expert(envs::manip_expert_plan(env));
  for (int k = 0; k < 400; ++k) {
    const envs::StepResult r = env.step(expert.act(env));
    if (r.terminated || r.truncated) return r.info.success;
  }
  return false;
}

/// The least distance (x-y) from a clutter cube to the segment from the target to the goal.
double clutter_to_path(const Eigen::VectorXf& obs, const envs::ManipGoal& goal) {
  const Eigen::Vector2d from(obs[3 + 3 * goal.object], obs[4 + 3 * goal.object]),
      to = goal.target.head<2>();
  double best = 1e9;
  for (int i = 0; i < 3; ++i) {
    if (i == goal.object) continue;
    const Eigen::Vector2d p(obs[3 + 3 * i], obs[4 + 3 * i]);
    const double u = std::clamp((p - from).dot(to - from) / (to - from).squaredNorm(), 0.0, 1.0);
    best = std::min(best, (p - (from + u * (to - from))).norm());
  }
  return best;
}

}  // namespace

// manip/grasp_blocked (issue 45's last point): blind replay solves our grasp 9 times in 10, so
// the variant carries the target low on a path the recorded world keeps clear and blocks that
// path at execution. Replaying the demo then runs into the blocker and fails; the expert planning
// from the world as it is (over the top) still succeeds, so the task stays solvable.
TEST(ManipSuite, GraspBlockedDefeatsBlindReplayButNotAnExpertPlanningFromTheWorldAsItIs) {
  const auto blocked = suite(envs::kManipGraspBlocked, 12, 0), plain = suite("manip/grasp", 12, 0);
  const envs::ManipOptions o;
  int on_path = 0, replayed = 0, replay_failed = 0, replanned = 0, plain_replayed = 0;
  for (const auto* s : {&blocked, &plain}) {
    const core::DemoSet set = s->generate(9, nullptr);
    envs::ManipEnv env(o, s->name());
    EXPECT_EQ(env.blocked(), s == &blocked);
    for (size_t i = 0; i < set.demos.size(); ++i) {
      const core::Demo& demo = set.demos[i];
      const envs::ManipGoal goal = envs::manip_goal(demo.task, 3);
      envs::Task executed;
      executed.info = demo.task;
      executed.demo = &demo;
      bool failed = false;
      if (s == &plain) {
        env.reset(executed, i);
        plain_replayed += replay(env, demo, &failed);
        continue;
      }
      // The demo: the recorded path was clear and the target went low along it.
      EXPECT_GE((goal.target.head<2>() -
                 Eigen::Vector2d(demo.observations(0, 3), demo.observations(0, 4)))
                    .norm(),
                envs::kManipBlockedDrawPath - 1e-6);
      EXPECT_GT(clutter_to_path(demo.observations.row(0).transpose(), goal), 0.05) << "demo " << i;
      double carried_max = 0;
      for (int k = 0; k < demo.length(); ++k) {
        const Eigen::Vector2d palm(demo.observations(k, 0), demo.observations(k, 1));
        const bool lifted = demo.observations(k, 5 + 3 * goal.object) > o.object_size / 2 + 0.005;
        const bool away =
            (palm - Eigen::Vector2d(demo.observations(0, 3), demo.observations(0, 4))).norm() >
                0.05 &&
            (palm - goal.target.head<2>()).norm() > 0.05;
        if (lifted && away) carried_max = std::max<double>(carried_max, demo.observations(k, 2));
      }
      EXPECT_GT(carried_max, 0) << "demo " << i << " never carries its target";
      EXPECT_LE(carried_max, o.blocked_carry + 1e-3) << "demo " << i << " carries high";
      // Execution: a clutter cube on the path.
      const Eigen::VectorXf start = env.reset(executed, i);
      on_path += clutter_to_path(start, goal) < 1e-3;
      const bool ok = replay(env, demo, &failed);
      replayed += ok;
      replay_failed += failed;
      env.reset(executed, i);
      replanned += replan(env);
    }
  }
  EXPECT_GE(on_path, 11) << "executions with a clutter cube on the carry path";
  EXPECT_GE(plain_replayed, 9) << "blind replay on plain grasp";
  EXPECT_LE(replayed, 1) << "blind replay on grasp_blocked";
  EXPECT_GE(replay_failed, 10) << "replays should fail by touching the blocker";
  EXPECT_GE(replanned, 11) << "the expert planning from the world as it is";
  std::printf(
      "blocked starts %d of 12; blind replay: grasp %d of 12, grasp_blocked %d of 12 (%d "
      "touched clutter); the expert replanned on grasp_blocked %d of 12\n",
      on_path, plain_replayed, replayed, replay_failed, replanned);
}

// In grasp_blocked the target touching clutter fails the task, as the gripper touching it does in
// every grasp ("without colliding with other objects", App. D.2); in plain grasp the carried
// target may push clutter aside.
TEST(ManipSuite, GraspBlockedFailsWhenTheCarriedTargetTouchesClutter) {
  const envs::ManipOptions o;
  core::TaskInfo task;
  // Target at (-0.1, 0); a clutter cube 12 cm along +x, in the way; another far off.
  task.start = {-0.1, 0.0, o.hover, -0.1, 0.0, 0.02, 0.0, 0.0, 0.25};
  envs::ManipGoal goal;
  goal.target = {0.15, 0.0, 0.1};
  goal.object = 0;
  task.goal = envs::manip_goal_values(goal);
  const auto carry_into = [&](const std::string& name) {
    envs::ManipEnv env(o, name);
    envs::Task t;
    t.info = task;
    t.time_limit = 400;
    env.reset(t, 0);
    const double grasp_z = o.object_size / 2 + envs::ManipWorld::kGraspHeight;
    envs::ManipExpert carry({{{-0.1, 0.0, o.hover}, true, 0},
                             {{-0.1, 0.0, grasp_z}, true, 0},
                             {{-0.1, 0.0, grasp_z}, false, 6},
                             {{-0.1, 0.0, o.blocked_carry}, false, 0},
                             {{0.15, 0.0, o.blocked_carry}, false, 0}});
    for (int k = 0; k < 200; ++k) {
      const envs::StepResult r = env.step(carry.act(env));
      if (r.terminated || r.truncated) return std::make_pair(r.info.failed, env.world().palm().x());
      if (carry.done()) break;
    }
    return std::make_pair(false, env.world().palm().x());
  };
  const auto [blocked_failed, blocked_x] = carry_into(envs::kManipGraspBlocked);
  const auto [plain_failed, plain_x] = carry_into("manip/grasp");
  EXPECT_TRUE(blocked_failed);
  // The target's leading face meets the clutter's when the palm is 8 cm on (12 cm less a cube).
  // Contacts are seen at the start of each physics step, so the failure may come a step later.
  EXPECT_GE(blocked_x, -0.1 + 0.08 - 0.01);
  EXPECT_LE(blocked_x, -0.1 + 0.08 + 0.025);
  EXPECT_GT(plain_x, blocked_x + 0.02)
      << "plain grasp failed as soon (failed: " << plain_failed << ")";
}
