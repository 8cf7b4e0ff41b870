// The control domain (Reacher and Pusher on MuJoCo) against hand-computed values and what a
// control user relies on: both observation layouts and Gymnasium's rewards, free motion decaying
// under damping, joint limits holding, a seed giving one trajectory, a restored state stepping on
// bit for bit, the Reacher expert's success, and MuJoCo's errors arriving as itorl's.

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "core/rng.h"
#include "envs/control/control_expert.h"
#include "envs/control/control_models.h"
#include "envs/control/control_suite.h"
#include "tests/test_support.h"

using namespace itorl;
using envs::ControlEnv;
using envs::ControlKind;
using envs::ControlOptions;

namespace {

ControlOptions revealed() {
  ControlOptions o;
  o.reveal_goal = true;
  return o;
}

// A task from explicit qpos / qvel and a goal.
envs::Task task(const Eigen::VectorXd& qpos, const Eigen::VectorXd& qvel, Eigen::Vector2d goal) {
  envs::Task t;
  t.info.start.assign(qpos.data(), qpos.data() + qpos.size());
  t.info.start.insert(t.info.start.end(), qvel.data(), qvel.data() + qvel.size());
  t.info.goal = {goal.x(), goal.y()};
  return t;
}

// Reacher's fingertip from its joint angles: links 0.1 m and 0.11 m.
Eigen::Vector2d reacher_tip(double q0, double q1) {
  return {0.1 * std::cos(q0) + 0.11 * std::cos(q0 + q1),
          0.1 * std::sin(q0) + 0.11 * std::sin(q0 + q1)};
}

Eigen::VectorXf constant(int n, float v) { return Eigen::VectorXf::Constant(n, v); }

}  // namespace

TEST(ReacherEnv, ObservationLayoutsAndRewardAreGymnasiumsComputedByHand) {
  Eigen::VectorXd q(4), v(4);
  q << 0.3, -0.5, 0.0, 0.0;
  v << 0.1, 0.2, 0.0, 0.0;
  const Eigen::Vector2d target(0.12, 0.05);
  ControlEnv hidden(ControlKind::kReacher, ControlOptions{});
  ControlEnv shown(ControlKind::kReacher, revealed());
  ASSERT_EQ(hidden.spec().observation_dim, 6);
  ASSERT_EQ(shown.spec().observation_dim, 10);
  const Eigen::VectorXf h = hidden.reset(task(q, v, target), 0);
  const Eigen::VectorXf s = shown.reset(task(q, v, target), 0);
  const float c0 = std::cos(0.3f), c1 = std::cos(-0.5f), s0 = std::sin(0.3f), s1 = std::sin(-0.5f);
  Eigen::VectorXf want_h(6), want_s(10);
  const Eigen::Vector2d d = reacher_tip(0.3, -0.5) - target;
  want_h << c0, c1, s0, s1, 0.1f, 0.2f;
  want_s << c0, c1, s0, s1, 0.12f, 0.05f, 0.1f, 0.2f, static_cast<float>(d.x()),
      static_cast<float>(d.y());
  EXPECT_TRUE(h.isApprox(want_h, 1e-5f)) << h.transpose();
  EXPECT_TRUE(s.isApprox(want_s, 1e-5f)) << s.transpose();
  // The task is hidden from the actor but not from the critics: ω is the target in decimetres.
  EXPECT_NEAR(hidden.task_param()[0], 1.2f, 1e-5);
  EXPECT_NEAR(hidden.task_param()[1], 0.5f, 1e-5);

  // One step: reward −‖tip − target‖ − ‖a‖² on the state after it (Gymnasium v5).
  Eigen::VectorXf a(2);
  a << 0.3f, -0.2f;
  const envs::StepResult r = shown.step(a);
  const Eigen::VectorXd after = shown.sim().qpos();
  const double dist = (reacher_tip(after[0], after[1]) - target).norm();
  EXPECT_NEAR(r.reward, -dist - (0.09 + 0.04), 1e-6);
  // The hidden-goal task pays only at the end, for success.
  EXPECT_EQ(hidden.step(a).reward, 0.0);
  EXPECT_FALSE(r.truncated);
}

TEST(PusherEnv, ObservationLayoutsAndRewardAreGymnasiumsComputedByHand) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(11), v = Eigen::VectorXd::Zero(11);
  q << 0.1, 0.2, -0.1, -0.5, 0.3, -0.4, 0.2, -0.2, 0.05, 0.0, 0.0;  // object offset y -0.2, x 0.05
  v.head<7>() << 0.01, -0.02, 0.03, -0.04, 0.05, -0.06, 0.07;
  const Eigen::Vector2d goal(0.50, 0.0);
  ControlEnv hidden(ControlKind::kPusher, ControlOptions{});
  ControlEnv shown(ControlKind::kPusher, revealed());
  ASSERT_EQ(hidden.spec().observation_dim, 20);
  ASSERT_EQ(shown.spec().observation_dim, 23);
  ASSERT_EQ(shown.spec().action_dim, 7);
  EXPECT_EQ(shown.spec().action_low[0], -2.0);
  const Eigen::VectorXf h = hidden.reset(task(q, v, goal), 0);
  const Eigen::VectorXf s = shown.reset(task(q, v, goal), 0);
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(s[i], q[i], 1e-6) << i;
    EXPECT_NEAR(s[7 + i], v[i], 1e-6) << i;
  }
  // The object: its slide joints' offsets (y first) from (0.45, -0.05), 0.275 below the arm's
  // base; the goal on the table's surface, 0.323 below.
  EXPECT_NEAR(s[17], 0.45 + 0.05, 1e-6);
  EXPECT_NEAR(s[18], -0.05 - 0.2, 1e-6);
  EXPECT_NEAR(s[19], -0.275, 1e-6);
  EXPECT_NEAR(s[20], 0.50, 1e-6);
  EXPECT_NEAR(s[21], 0.0, 1e-6);
  EXPECT_NEAR(s[22], -0.323, 1e-6);
  EXPECT_TRUE(h.isApprox(s.head(20), 1e-6f));
  EXPECT_NEAR(hidden.task_param()[0], 5.0f, 1e-5);

  Eigen::VectorXf a = constant(7, 0.5f);
  const envs::StepResult r = shown.step(a);
  const Eigen::Vector3d tip(r.observation[14], r.observation[15], r.observation[16]);
  const Eigen::Vector3d object(r.observation[17], r.observation[18], r.observation[19]);
  const Eigen::Vector3d g(r.observation[20], r.observation[21], r.observation[22]);
  EXPECT_NEAR(r.reward, -(object - g).norm() - 0.1 * 7 * 0.25 - 0.5 * (object - tip).norm(), 1e-5);
}

TEST(ControlEnv, FreeMotionDecaysUnderDamping) {
  for (const ControlKind kind : {ControlKind::kReacher, ControlKind::kPusher}) {
    ControlEnv env(kind, ControlOptions{});
    const int nq = env.sim().model().nq();
    Eigen::VectorXd q = Eigen::VectorXd::Zero(nq), v = Eigen::VectorXd::Zero(nq);
    if (kind == ControlKind::kReacher)
      v.head<2>() << 2.0, -2.0;
    else
      v.head<7>() << 0.5, 0.5, 0.5, -0.5, 0.5, -0.5, 0.5;
    if (kind == ControlKind::kPusher) q[3] = -1.0, q[5] = -0.5;  // inside the limits
    env.reset(task(q, v, {0.0, 0.0}), 0);
    const int n = kind == ControlKind::kReacher ? 2 : 7;
    double speed = env.sim().qvel().head(n).norm();
    const double initial = speed;
    for (int t = 0; t < 40; ++t) {
      env.step(Eigen::VectorXf::Zero(n));
      const double now = env.sim().qvel().head(n).norm();
      EXPECT_LE(now, speed * (1 + 1e-9)) << envs::control_kind_name(kind) << " step " << t;
      speed = now;
    }
    EXPECT_LT(speed, 0.5 * initial) << envs::control_kind_name(kind);
  }
}

TEST(ControlEnv, JointLimitsHoldUnderFullTorque) {
  ControlEnv reacher(ControlKind::kReacher, ControlOptions{});
  reacher.reset(task(Eigen::VectorXd::Zero(4), Eigen::VectorXd::Zero(4), {0.1, 0.0}), 0);
  Eigen::VectorXf push(2);
  push << 0.0f, 1.0f;
  double most = 0;
  for (int t = 0; t < 30; ++t) {
    reacher.step(push);
    most = std::max(most, reacher.sim().qpos()[1]);
  }
  // Full torque is 200 N·m against MuJoCo's soft limit (default solref): it gives a little, as
  // in Gymnasium, and pushes back: released, the joint returns inside its range.
  EXPECT_GT(most, 2.9);
  EXPECT_LT(most, 3.3);
  for (int t = 0; t < 19; ++t) reacher.step(Eigen::VectorXf::Zero(2));
  EXPECT_LT(reacher.sim().qpos()[1], 3.0 + 1e-3);

  ControlEnv pusher(ControlKind::kPusher, ControlOptions{});
  const envs::MujocoModel& m = pusher.sim().model();
  const char* joints[] = {"r_shoulder_pan_joint", "r_shoulder_lift_joint", "r_upper_arm_roll_joint",
                          "r_elbow_flex_joint",   "r_forearm_roll_joint",  "r_wrist_flex_joint",
                          "r_wrist_roll_joint"};
  for (const float sign : {1.0f, -1.0f}) {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(11);
    q[3] = -1.0, q[5] = -0.5;
    pusher.reset(task(q, Eigen::VectorXd::Zero(11), {0.45, -0.05}), 0);
    for (int t = 0; t < 99; ++t) pusher.step(constant(7, 2.0f * sign));
    const Eigen::VectorXd at = pusher.sim().qpos();
    for (int j = 0; j < 7; ++j) {
      const Eigen::Vector2d range = m.joint_range(m.joint(joints[j]));
      EXPECT_GT(at[j], range[0] - 0.05) << joints[j];
      EXPECT_LT(at[j], range[1] + 0.05) << joints[j];
    }
  }
}

TEST(ControlEnv, ASeedGivesOneTrajectoryAndARestoredStateStepsOnBitForBit) {
  for (const ControlKind kind : {ControlKind::kReacher, ControlKind::kPusher}) {
    ControlEnv a(kind, ControlOptions{}), b(kind, ControlOptions{});
    const int n = a.spec().action_dim;
    envs::Task t;  // a Gymnasium episode drawn from the seed
    Eigen::VectorXf oa = a.reset(t, 77), ob = b.reset(t, 77);
    ASSERT_EQ(oa, ob);
    EXPECT_NE(a.reset(t, 78), oa);
    a.reset(t, 77);
    core::Rng rng(5);
    std::vector<Eigen::VectorXf> actions;
    Eigen::VectorXd mid;
    for (int k = 0; k < 30; ++k) {
      Eigen::VectorXf u(n);
      for (int i = 0; i < n; ++i) u[i] = static_cast<float>(rng.uniform(-1, 1));
      actions.push_back(u);
      const auto ra = a.step(u), rb = b.step(u);
      ASSERT_EQ(ra.observation, rb.observation) << envs::control_kind_name(kind) << " step " << k;
      ASSERT_EQ(ra.reward, rb.reward);
      if (k == 14) mid = a.sim().state();
    }
    // From the state after step 14, the same actions give the same observations, bit for bit.
    envs::Task restore;
    restore.info.goal = {a.goal().x(), a.goal().y()};
    restore.start.assign(mid.data(), mid.data() + mid.size());
    ControlEnv c(kind, ControlOptions{});
    c.reset(restore, 0);
    b.reset(t, 77);
    for (int k = 0; k < 30; ++k) {
      const auto rb = b.step(actions[static_cast<size_t>(k)]);
      if (k > 14) {
        const auto rc = c.step(actions[static_cast<size_t>(k)]);
        ASSERT_EQ(rc.observation, rb.observation) << envs::control_kind_name(kind) << " " << k;
      }
    }
  }
}

TEST(ReacherExpert, EndsAtLeast95PercentOfDrawnEpisodesWithinTwoCentimetres) {
  ControlEnv env(ControlKind::kReacher, ControlOptions{});
  envs::ReacherExpert expert;
  int success = 0;
  double distance = 0;
  const int episodes = 200;
  for (int e = 0; e < episodes; ++e) {
    env.reset(envs::Task{}, static_cast<uint64_t>(1000 + e));
    envs::StepResult r;
    do r = env.step(expert.act(env));
    while (!r.truncated);
    success += r.info.success ? 1 : 0;
    distance += env.goal_distance();
  }
  std::printf("Reacher expert: %d of %d within 2 cm, mean final distance %.2f mm\n", success,
              episodes, 1000 * distance / episodes);
  EXPECT_GE(success, 0.95 * episodes);
}

TEST(ControlSuite, TheReacherSuiteRecordsDemosThatReplayAndReportsTheExpertsRate) {
  envs::SuiteOptions s;
  s.name = "control/reacher";
  s.train_demos_per_map = 3;
  s.new_demos_per_map = 2;
  const envs::ControlSuite suite(s, ControlOptions{});
  const core::DemoSet set = suite.generate(4, nullptr);
  ASSERT_EQ(set.demos.size(), 5u);
  ASSERT_FALSE(set.notes.empty());
  EXPECT_NE(set.notes[0].find("reacher expert"), std::string::npos) << set.notes[0];
  for (const core::Demo& d : set.demos) {
    EXPECT_EQ(d.length(), ControlEnv::kReacherSteps);
    EXPECT_EQ(d.observations.cols(), 6);
    EXPECT_EQ(d.env_states.cols(), 12);  // qpos 4, qvel 4, warm start 4
    // The demo's actions replayed from its start give its observations exactly.
    ControlEnv env(ControlKind::kReacher, ControlOptions{});
    envs::Task t;
    t.info = d.task;
    Eigen::VectorXf o = env.reset(t, 0);
    ASSERT_EQ(o, d.observations.row(0).transpose());
    for (int k = 0; k < d.length(); ++k) {
      o = env.step(d.actions.row(k).transpose()).observation;
      ASSERT_EQ(o, d.observations.row(k + 1).transpose()) << k;
    }
  }
}

TEST(ControlSuite, PusherWithoutAnExpertLoaderIsRefusedNamingTheKey) {
  envs::SuiteOptions s;
  s.name = "control/pusher";
  s.train_demos_per_map = 1;
  s.new_demos_per_map = 0;
  const envs::ControlSuite suite(s, ControlOptions{});
  try {
    suite.generate(1, nullptr);
    FAIL() << "generated Pusher demos without an expert";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("control.pusher_expert"), std::string::npos) << e.what();
  }
}

TEST(Mujoco, ABrokenModelIsAnErrorNamingItNotAnExit) {
  try {
    envs::MujocoModel m(
        "<mujoco><worldbody><body><joint type=\"nonsense\"/></body></worldbody>"
        "</mujoco>",
        "broken.xml");
    FAIL() << "a broken model compiled";
  } catch (const core::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("broken.xml"), std::string::npos) << what;
    EXPECT_NE(what.find("nonsense"), std::string::npos) << what;
  }
}

TEST(Mujoco, AnErrorInsideASimulationIsAnErrorNotAnExit) {
  // Ten free spheres, apart at the model's own configuration: the smallest stack that compiles
  // the model has no room for the contacts of all ten piled on one spot, so the forward pass
  // there raises "stack overflow" from inside MuJoCo, through the handler installed here.
  std::string bodies;
  for (int i = 0; i < 10; ++i)
    bodies += "<body pos=\"" + std::to_string(i) +
              " 0 0\"><freejoint/><geom type=\"sphere\" size=\"0.1\"/></body>";
  bool thrown = false, compiled = false;
  for (int nstack = 200; nstack <= 20000 && !thrown; nstack += 100) {
    const std::string xml = "<mujoco><size nstack=\"" + std::to_string(nstack) + "\"/><worldbody>" +
                            bodies + "</worldbody></mujoco>";
    std::shared_ptr<const envs::MujocoModel> m;
    try {
      m = std::make_shared<const envs::MujocoModel>(xml, "small_stack.xml");
    } catch (const core::Error&) {
      continue;  // too small even to compile
    }
    compiled = true;
    envs::MujocoSim sim(m);
    Eigen::VectorXd piled = Eigen::VectorXd::Zero(m->nq());
    for (int i = 0; i < 10; ++i) piled[7 * i + 3] = 1;  // every sphere at the origin, upright
    try {
      sim.set_positions(piled, Eigen::VectorXd::Zero(m->nv()));
      sim.step(Eigen::VectorXd::Zero(0), 1);
      break;  // the stack held: nothing to provoke with this model
    } catch (const core::Error& e) {
      EXPECT_NE(std::string(e.what()).find("MuJoCo"), std::string::npos) << e.what();
      thrown = true;
    }
  }
  EXPECT_TRUE(compiled);
  EXPECT_TRUE(thrown) << "the smallest stack that compiled held the piled spheres";
}

TEST(ReacherEnv, AVelocityHorizonAddsWhereTheFingertipsVelocityCarriesIt) {
  ControlOptions o;
  o.reacher_velocity_horizon = 0.1;
  ControlEnv env(ControlKind::kReacher, o);
  ControlEnv plain(ControlKind::kReacher, ControlOptions{});
  ASSERT_EQ(plain.spec().feature_dim, 2);
  ASSERT_EQ(env.spec().feature_dim, 4);
  Eigen::VectorXd q(4), v(4);
  q << 0.7, -1.1, 0.0, 0.0;
  v << 2.0, -3.0, 0.0, 0.0;
  const Eigen::Vector2d target(0.1, 0.1);
  env.reset(task(q, v, target), 0);
  const Eigen::VectorXf f = env.features();
  // The velocity by central differences of the fingertip's position along q̇.
  const double h = 1e-6;
  const Eigen::Vector2d ahead = reacher_tip(q[0] + h * v[0], q[1] + h * v[1]);
  const Eigen::Vector2d behind = reacher_tip(q[0] - h * v[0], q[1] - h * v[1]);
  const Eigen::Vector2d velocity = (ahead - behind) / (2 * h);
  const Eigen::Vector2d tip = reacher_tip(q[0], q[1]);
  EXPECT_NEAR(f[0], 10 * tip.x(), 1e-5);
  EXPECT_NEAR(f[1], 10 * tip.y(), 1e-5);
  EXPECT_NEAR(f[2], 10 * 0.1 * velocity.x(), 1e-4);  // decimetres covered in τ = 0.1 s
  EXPECT_NEAR(f[3], 10 * 0.1 * velocity.y(), 1e-4);
  // At rest the velocity part is zero and the position part is the plain env's.
  plain.reset(task(q, Eigen::VectorXd::Zero(4), target), 0);
  env.reset(task(q, Eigen::VectorXd::Zero(4), target), 0);
  EXPECT_TRUE(env.features().head(2).isApprox(plain.features()));
  EXPECT_EQ(env.features().tail(2).norm(), 0.0f);
  o.reacher_velocity_horizon = -1;
  try {
    ControlEnv bad(ControlKind::kReacher, o);
    ADD_FAILURE() << "a negative velocity horizon was accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("control.reacher_velocity_horizon"), std::string::npos)
        << e.what();
  }
}

// train.start_noise perturbs a Reacher training start as execution does (paper App. C.2): the arm
// angles redrawn at the demo's first step with the spread reset() gives, moved by as much later;
// the target and everything else stay the demo's. Noise 0 is the demo's state itself.
TEST(ControlSuite, ReacherTrainingStartsArePerturbedAsExecutionIs) {
  envs::SuiteOptions s;
  s.name = "control/reacher";
  s.train_demos_per_map = 2;
  s.new_demos_per_map = 0;
  const ControlOptions o;
  const envs::ControlSuite suite(s, o);
  const core::DemoSet set = suite.generate(4, nullptr);
  const core::Demo& demo = set.demos[0];
  ControlEnv env(ControlKind::kReacher, o);
  const auto row = [&](int k) { return itorl::testing::env_state(demo, k); };
  core::Rng rng(9);
  EXPECT_EQ(env.start_state(demo, 0, 0.0, rng), row(0));
  envs::Task executed;
  executed.info = demo.task;
  executed.demo = &demo;
  const double a = o.perturbation.arm_noise;
  for (const int k : {0, 20}) {
    double lo = 1e9, hi = -1e9;
    for (int i = 0; i < 300; ++i) {
      const auto st = env.start_state(demo, k, envs::kStartNoiseUnit, rng);
      const double d = k == 0 ? st[0] : st[0] - row(k)[0];
      lo = std::min(lo, d), hi = std::max(hi, d);
      for (size_t j = 2; j < st.size(); ++j) ASSERT_EQ(st[j], row(k)[j]) << "value " << j;
    }
    EXPECT_GT(lo, -a - 1e-12);  // U(±arm_noise), as reset() draws an execution's angles
    EXPECT_LT(hi, a);
    EXPECT_LT(lo, -0.8 * a);
    EXPECT_GT(hi, 0.8 * a);
  }
  // At step 0 a training start and an execution start are drawn alike: both in U(±arm_noise).
  for (uint64_t seed = 0; seed < 20; ++seed) {
    env.reset(executed, seed);
    EXPECT_LE(std::abs(env.sim().qpos()[0]), a);
  }
}

TEST(ControlSuite, PusherTrainingStartsMoveTheObjectOnly) {
  ControlEnv env(ControlKind::kPusher, ControlOptions{});
  // A demo of one recorded state: a Gymnasium episode's start.
  envs::Task drawn;
  env.reset(drawn, 12);
  core::Demo demo;
  const Eigen::VectorXd st = env.sim().state();
  demo.env_states = core::MatrixRD(1, st.size());
  demo.env_states.row(0) = st.transpose();
  core::Rng rng(2);
  double sq = 0;
  const int draws = 400;
  for (int i = 0; i < draws; ++i) {
    const auto s = env.start_state(demo, 0, envs::kStartNoiseUnit, rng);
    for (int j = 0; j < st.size(); ++j)
      if (j != 7 && j != 8) ASSERT_EQ(s[static_cast<size_t>(j)], st[j]) << "value " << j;
    sq += std::pow(s[8] - st[8], 2);
  }
  EXPECT_NEAR(std::sqrt(sq / draws), ControlOptions{}.perturbation.object_noise, 0.0015);
}
