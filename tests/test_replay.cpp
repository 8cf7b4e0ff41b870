#include <gtest/gtest.h>

#include "algos/replay.h"

using namespace itorl;

namespace {
std::vector<core::Demo> demos(int n) {
  std::vector<core::Demo> out(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    auto& d = out[static_cast<size_t>(i)];
    const int T = 4 + i;
    d.observations =
        core::MatrixRF::Constant(T + 1, 3, static_cast<float>(100 + i));  // expert rows: 100 + i
    d.actions = core::MatrixRF::Zero(T, 2);
    d.features = core::MatrixRF::Zero(T + 1, 2);
    d.rewards.assign(static_cast<size_t>(T), 0.0);
    d.terminations.assign(static_cast<size_t>(T), 0);
    d.terminations.back() = 1;
    d.task.task_param = {0.f};
  }
  return out;
}
}  // namespace

TEST(ReplayBuffer, BatchDrawsKDemosGroupedWithTheirShareOfExpertData) {
  const auto ds = demos(8);
  std::vector<const core::Demo*> p;
  for (const auto& d : ds) p.push_back(&d);
  algos::ReplayOptions o;
  o.min_per_demo = 10;
  algos::ReplayBuffer buffer(p, o, algos::ImitatorReward({}));
  EXPECT_EQ(buffer.capacity_per_demo(), 100000 / 8);
  for (int demo = 0; demo < 8; ++demo)
    for (int k = 0; k < 3; ++k) {
      const float obs[3] = {static_cast<float>(demo), 0, 0}, act[2] = {0, 0};
      buffer.add(demo, obs, act, 0.5f, obs, false);
    }
  core::Rng rng(1);
  const algos::Batch b = buffer.sample(256, rng);
  ASSERT_EQ(b.observations.size(0), 5 * 51);
  EXPECT_EQ(b.demos.demos(), 5);
  EXPECT_TRUE(b.demos.contiguous);
  int expert = 0;
  for (int64_t row = 0; row < b.observations.size(0); ++row) {
    const float x = b.observations[row][0].item<float>();
    expert += x >= 100;
    // Each row belongs to its group's demo: own transitions carry the demo index, expert ones 100 +
    // index.
    const int64_t group = row / 51;
    const float own = b.demos.states[group][0][0].item<float>() - 100;
    EXPECT_TRUE(x == own || x == own + 100) << row;
  }
  EXPECT_EQ(expert, 5 * 11);  // ⌈0.2 · 51⌉ per demo
  // Expert transitions carry R_Itor = 1 on the demo itself, and their termination flags.
  EXPECT_GT(b.rewards.max().item<float>(), 0.99f);
}

TEST(ReplayBuffer, RingOverwritesTheOldest) {
  const auto ds = demos(1);
  algos::ReplayOptions o;
  o.size = 5;
  o.min_per_demo = 5;
  o.demo_fraction = 0.0;
  algos::ReplayBuffer buffer({&ds[0]}, o, algos::ImitatorReward({}));
  for (int k = 0; k < 12; ++k) {
    const float obs[3] = {static_cast<float>(k), 0, 0}, act[2] = {0, 0};
    buffer.add(0, obs, act, 0.f, obs, false);
  }
  EXPECT_EQ(buffer.size(), 5);
  core::Rng rng(2);
  const auto b = buffer.sample(64, rng);
  EXPECT_GE(b.observations.select(1, 0).min().item<float>(), 7.f);
}

TEST(ReplayBuffer, SaveLoadRoundTrip) {
  const auto ds = demos(2);
  algos::ReplayOptions o;
  o.min_per_demo = 8;
  o.size = 16;
  algos::ReplayBuffer a({&ds[0], &ds[1]}, o, algos::ImitatorReward({})),
      b({&ds[0], &ds[1]}, o, algos::ImitatorReward({}));
  for (int k = 0; k < 11; ++k) {
    const float obs[3] = {static_cast<float>(k), 1, 2}, act[2] = {0.5f, -0.5f};
    a.add(k % 2, obs, act, static_cast<float>(k), obs, k == 3);
  }
  torch::serialize::OutputArchive out;
  a.save(out);
  std::stringstream stream;
  out.save_to(stream);
  torch::serialize::InputArchive in;
  in.load_from(stream);
  b.load(in);
  core::Rng r1(3), r2(3);
  const auto x = a.sample(32, r1), y = b.sample(32, r2);
  EXPECT_TRUE(torch::equal(x.observations, y.observations));
  EXPECT_TRUE(torch::equal(x.rewards, y.rewards));
  EXPECT_TRUE(torch::equal(x.terminated, y.terminated));
}
