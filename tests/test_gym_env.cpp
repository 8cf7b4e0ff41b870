// python::GymEnv and GymVecEnv (the C++ half of itorl.make and itorl.make_vec), torch-free so the
// sanitizer build runs them too.
#include "python/gym_env.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "envs/registry.h"

namespace {

using itorl::core::Error;
using itorl::python::GymEnv;
using itorl::python::GymVecEnv;
using itorl::python::ResetOptions;

struct Maze {
  std::shared_ptr<const itorl::envs::TaskSuite> suite =
      itorl::envs::make_preset_suite("maze/single/noobs/coord", "tiny");
  std::shared_ptr<const itorl::core::DemoSet> demos =
      std::make_shared<itorl::core::DemoSet>(suite->generate(3, nullptr));
};

const Maze& maze() {
  static const Maze m;
  return m;
}

std::string error_of(GymEnv& env, const ResetOptions& options) {
  try {
    env.reset(5, options);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(GymEnv, OptionsThatDoNotFitAreRefusedBeforeTheRandomStreamMoves) {
  GymEnv a(maze().suite, maze().demos, 1), b(maze().suite, maze().demos, 1);
  const auto first_a = a.reset(1, {});
  const auto first_b = b.reset(1, {});
  EXPECT_EQ(first_a, first_b);
  ResetOptions past, noisy, huge, negative;
  past.demo = 1 << 20;
  noisy.start_noise = 101;
  huge.start_noise = 1e39;  // a Box2D assertion (SIGABRT) once it reached the engine as a float
  negative.start_step = -1;
  EXPECT_NE(error_of(b, past).find("demo: 1048576 is past the"), std::string::npos);
  EXPECT_NE(error_of(b, noisy).find("start_noise: expected a number in [0, 100]"),
            std::string::npos);
  EXPECT_NE(error_of(b, huge).find("start_noise"), std::string::npos);
  EXPECT_NE(error_of(b, negative).find("start_step: must be >= 0"), std::string::npos);
  // b was told seed 5 four times and refused each: it goes on as a does.
  EXPECT_EQ(a.reset(std::nullopt, {}), b.reset(std::nullopt, {}));
  EXPECT_EQ(a.demo_index(), b.demo_index());
}

TEST(GymEnv, ADrawnDemoIsOneLongEnoughForTheStartStep) {
  GymEnv env(maze().suite, maze().demos, 0);
  int longest = 0, shortest = std::numeric_limits<int>::max();
  for (const int i : maze().demos->indices("train")) {
    longest = std::max(longest, maze().demos->demos[static_cast<size_t>(i)].length());
    shortest = std::min(shortest, maze().demos->demos[static_cast<size_t>(i)].length());
  }
  ASSERT_LT(shortest, longest) << "the tiny maze's demos should differ in length";
  ResetOptions late;
  late.start_step = longest;
  for (uint64_t seed = 0; seed < 8; ++seed) {
    env.reset(seed, late);
    EXPECT_EQ(env.demo().length(), longest);
  }
  late.start_step = longest + 1;
  EXPECT_NE(error_of(env, late).find("past the end of every demo of split train"),
            std::string::npos);
}

TEST(GymVecEnv, ABadRowStepsNoEnvAndTheOthersGoOnAsIfItNeverCame) {
  const int N = 3, S = maze().suite->spec().observation_dim, A = maze().suite->spec().action_dim;
  GymVecEnv a(maze().suite, maze().demos, N, 0, 2), b(maze().suite, maze().demos, N, 0, 2);
  std::vector<float> obs_a(N * S), obs_b(N * S), actions(N * A, 0.3f);
  std::vector<double> rewards(N);
  std::vector<uint8_t> term(N), trunc(N), reset(N);
  a.reset(0, {}, {}, obs_a.data());
  b.reset(0, {}, {}, obs_b.data());
  std::vector<float> bad = actions;
  bad[A] = std::numeric_limits<float>::quiet_NaN();  // env 1
  try {
    b.step(bad.data(), obs_b.data(), rewards.data(), term.data(), trunc.data(), reset.data());
    ADD_FAILURE() << "a NaN action was taken";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("env 1: non-finite value at 0 (no env stepped)"),
              std::string::npos)
        << e.what();
  }
  a.step(actions.data(), obs_a.data(), rewards.data(), term.data(), trunc.data(), reset.data());
  b.step(actions.data(), obs_b.data(), rewards.data(), term.data(), trunc.data(), reset.data());
  EXPECT_EQ(obs_a, obs_b);
}

TEST(GymVecEnv, ABadPlaceInResetResetsNoEnv) {
  const int N = 3, S = maze().suite->spec().observation_dim, A = maze().suite->spec().action_dim;
  GymVecEnv vec(maze().suite, maze().demos, N, 0, 1);
  std::vector<float> obs(N * S), actions(N * A, 0.f);
  std::vector<double> rewards(N);
  std::vector<uint8_t> term(N), trunc(N), reset(N);
  EXPECT_THROW(vec.reset(0, {}, {0, 1 << 20, 0}, obs.data()), Error);
  for (int i = 0; i < N; ++i) EXPECT_FALSE(vec.env(i).started()) << i;
  EXPECT_THROW(
      vec.step(actions.data(), obs.data(), rewards.data(), term.data(), trunc.data(), reset.data()),
      Error);
}
