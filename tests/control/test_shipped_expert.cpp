// The Pusher expert itorl ships (data/experts/control_pusher, a `sac` policy exported with
// `itorl export`): found through the data folders, loaded, and recording demos.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "algos/run_expert.h"
#include "core/demo.h"
#include "core/error.h"
#include "envs/control/control_suite.h"

using namespace itorl;

TEST(ShippedExpert, ThePusherPolicyLoadsAndSucceedsOnAHandfulOfEpisodes) {
  algos::install_policy_expert_loader();
  envs::SuiteOptions s;
  s.name = "control/pusher";
  s.train_demos_per_map = 5;
  s.new_demos_per_map = 0;
  const core::DemoSet set = envs::ControlSuite(s, envs::ControlOptions{}).generate(7, nullptr);
  ASSERT_EQ(set.demos.size(), 5u);
  ASSERT_FALSE(set.notes.empty());
  int succeeded = 0, tried = 0;
  ASSERT_EQ(std::sscanf(set.notes.back().c_str(), "pusher expert: %d of %d", &succeeded, &tried), 2)
      << set.notes.back();
  EXPECT_EQ(succeeded, 5);
  // The shipped expert succeeds on about a third of the tasks drawn (70 of 220 recording the
  // small preset): at least one in eight here.
  EXPECT_LE(tried, 40) << set.notes.back();
  for (const auto& demo : set.demos) EXPECT_EQ(demo.length(), 100);  // Pusher's episode length
}
