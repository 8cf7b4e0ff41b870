// core::DemoRecorder: a demo assembled step by step has every field in place, and a recording
// whose rows change width or lose their env states part-way is refused.
#include <gtest/gtest.h>

#include "core/demo_recorder.h"
#include "core/error.h"

using namespace itorl;

namespace {
Eigen::VectorXf f(std::initializer_list<float> v) {
  Eigen::VectorXf x(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (float e : v) x[i++] = e;
  return x;
}
Eigen::VectorXd d(std::initializer_list<double> v) {
  Eigen::VectorXd x(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double e : v) x[i++] = e;
  return x;
}
}  // namespace

TEST(DemoRecorder, RecordsEveryFieldIncludingTheFinalStep) {
  core::DemoRecorder r;
  r.begin(f({0, 0}), f({10}), d({1, 2, 3}));
  r.step(f({1}), 0.5, false, false, f({1, 0}), f({11}), d({4, 5, 6}));
  r.step(f({-1}), 1.0, true, false, f({2, 0}), f({12}), d({7, 8, 9}));
  EXPECT_EQ(r.length(), 2);
  core::TaskInfo task;
  task.goal = {3, 4};
  const core::Demo demo = r.finish(task);
  EXPECT_EQ(demo.length(), 2);
  EXPECT_EQ(demo.task.goal, task.goal);
  ASSERT_EQ(demo.observations.rows(), 3);
  EXPECT_EQ(demo.observations(2, 0), 2.0f);
  EXPECT_EQ(demo.features(1, 0), 11.0f);
  EXPECT_EQ(demo.actions(1, 0), -1.0f);
  ASSERT_EQ(demo.env_states.rows(), 3);
  EXPECT_EQ(demo.env_states(2, 2), 9.0);
  EXPECT_EQ(demo.rewards, (std::vector<double>{0.5, 1.0}));
  EXPECT_EQ(demo.terminations, (std::vector<uint8_t>{0, 1}));
  EXPECT_EQ(demo.truncations, (std::vector<uint8_t>{0, 0}));
  EXPECT_EQ(r.length(), 0);  // emptied by finish()
}

TEST(DemoRecorder, WithoutStatesTheDemoHasNoEnvStateColumns) {
  core::DemoRecorder r;
  r.begin(f({0}), f({0}));
  r.step(f({1}), 0, false, true, f({1}), f({1}));
  EXPECT_EQ(r.finish({}).env_states.cols(), 0);
}

TEST(DemoRecorder, RowsThatChangeWidthOrStatesGivenForSomeStepsAreRefused) {
  core::DemoRecorder r;
  r.begin(f({0, 0}), f({0}));
  r.step(f({1}), 0, false, false, f({1, 0, 0}), f({1}));
  EXPECT_THROW(r.finish({}), core::Error);
  core::DemoRecorder s;
  s.begin(f({0}), f({0}), d({1}));
  s.step(f({1}), 0, false, false, f({1}), f({1}));
  EXPECT_THROW(s.finish({}), core::Error);
  core::DemoRecorder never;
  EXPECT_THROW(never.step(f({1}), 0, false, false, f({1}), f({1})), core::Error);
}
