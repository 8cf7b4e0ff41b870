#include <gtest/gtest.h>

#include <sstream>

#include "algos/replay.h"
#include "core/error.h"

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

namespace {
std::string saved(const algos::ReplayBuffer& buffer) {
  torch::serialize::OutputArchive out;
  buffer.save(out);
  std::stringstream stream;
  out.save_to(stream);
  return stream.str();
}

void load(algos::ReplayBuffer& buffer, const std::string& bytes) {
  std::stringstream stream(bytes);
  torch::serialize::InputArchive in;
  in.load_from(stream);
  buffer.load(in);
}

// A checkpoint's replay part as versions before the change wrote it: demo 0's ring whole (8 rows
// of 3 observation and 2 action columns), its observations `observations` (24 values).
std::string whole_ring(const torch::Tensor& observations, int64_t next, int64_t count) {
  torch::serialize::OutputArchive out;
  out.write("replay/0/observations", observations);
  out.write("replay/0/next_observations", observations);
  out.write("replay/0/actions", torch::zeros({16}));
  out.write("replay/0/rewards", torch::zeros({8}));
  out.write("replay/0/terminated", torch::zeros({8}));
  out.write("replay/0/cursor", torch::tensor({next, count}, torch::kLong));
  std::stringstream stream;
  out.save_to(stream);
  return stream.str();
}

void add(algos::ReplayBuffer& buffer, int demo, int k) {
  const float obs[3] = {static_cast<float>(k), 1, 2}, act[2] = {0.5f, -0.5f};
  buffer.add(demo, obs, act, static_cast<float>(k), obs, k % 7 == 0);
}
}  // namespace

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
  load(b, saved(a));
  core::Rng r1(3), r2(3);
  const auto x = a.sample(32, r1), y = b.sample(32, r2);
  EXPECT_TRUE(torch::equal(x.observations, y.observations));
  EXPECT_TRUE(torch::equal(x.rewards, y.rewards));
  EXPECT_TRUE(torch::equal(x.terminated, y.terminated));
}

// A privileged critic (critic.privileged) needs the env's features at s and s' of every
// transition: own rows keep what add() was given, expert rows the demo's, and a checkpoint
// carries them; one written without them is refused by a buffer that needs them.
TEST(ReplayBuffer, StoresTheFeaturesOfStateAndNextStateWhenAskedAndCheckpointsThem) {
  auto ds = demos(2);
  for (auto& d : ds)
    for (Eigen::Index t = 0; t < d.features.rows(); ++t) d.features.row(t) << 500.f + t, -1.f;
  algos::ReplayOptions o;
  o.min_per_demo = 8;
  o.size = 16;
  const std::vector<const core::Demo*> p{&ds[0], &ds[1]};
  algos::ReplayBuffer a(p, o, algos::ImitatorReward({}), /*store_features=*/true),
      b(p, o, algos::ImitatorReward({}), true), plain(p, o, algos::ImitatorReward({}));
  EXPECT_TRUE(a.stores_features());
  EXPECT_FALSE(plain.stores_features());
  const float act[2] = {0, 0};
  for (int k = 0; k < 6; ++k) {
    const float obs[3] = {static_cast<float>(k), 0, 0}, f[2] = {static_cast<float>(k), 7.f},
                g[2] = {static_cast<float>(k) + 0.5f, 8.f};
    a.add(k % 2, obs, act, 0.f, obs, false, f, g);
    EXPECT_THROW(a.add(k % 2, obs, act, 0.f, obs, false), core::Error) << "no features given";
    plain.add(k % 2, obs, act, 0.f, obs, false);
  }
  core::Rng rng(2);
  const algos::Batch x = a.sample(40, rng);
  ASSERT_EQ(x.features.sizes(), (std::vector<int64_t>{40, 2}));
  int own = 0, expert = 0;
  for (int64_t r = 0; r < 40; ++r) {
    const float obs = x.observations[r][0].item<float>(), f0 = x.features[r][0].item<float>(),
                g0 = x.next_features[r][0].item<float>();
    if (obs >= 100) {  // an expert row: the demo's own features, step t and t + 1
      ++expert;
      EXPECT_EQ(x.features[r][1].item<float>(), -1.f);
      EXPECT_EQ(g0, f0 + 1) << r;
    } else {
      ++own;
      EXPECT_EQ(f0, obs) << r;
      EXPECT_EQ(x.features[r][1].item<float>(), 7.f);
      EXPECT_EQ(g0, obs + 0.5f);
      EXPECT_EQ(x.next_features[r][1].item<float>(), 8.f);
    }
  }
  EXPECT_GT(own, 0);
  EXPECT_GT(expert, 0);
  EXPECT_FALSE(plain.sample(40, rng).features.defined());

  load(b, saved(a));
  core::Rng r1(3), r2(3);
  EXPECT_TRUE(torch::equal(a.sample(32, r1).features, b.sample(32, r2).features));
  algos::ReplayBuffer c(p, o, algos::ImitatorReward({}), true);
  try {
    load(c, saved(plain));
    FAIL() << "a checkpoint without features loaded";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "replay/0/features");
  }
}

// A ring that has not wrapped is written as the rows it holds, not its whole capacity: a run on
// 240 maps has 1200 rings of 1000 rows, a few hundred of each filled, and its checkpoints were
// five times the size of what they held. After a load the ring goes on as if never saved.
TEST(ReplayBuffer, ACheckpointHoldsTheTransitionsStoredNotTheWholeCapacity) {
  const auto ds = demos(2);
  algos::ReplayOptions o;
  o.min_per_demo = 1000;
  o.size = 0;
  algos::ReplayBuffer a({&ds[0], &ds[1]}, o, algos::ImitatorReward({})),
      b({&ds[0], &ds[1]}, o, algos::ImitatorReward({}));
  for (int k = 0; k < 10; ++k) add(a, 0, k);
  const std::string bytes = saved(a);
  // 10 rows of 3 + 3 + 2 + 1 + 1 floats are 400 bytes; 1000 rows would be 40,000.
  EXPECT_LT(bytes.size(), 12000u);
  load(b, bytes);
  EXPECT_EQ(b.size(), 10);
  // Both go on past the capacity (the ring wraps) and stay equal, demo 1 (empty when saved) too.
  for (int k = 10; k < 1500; ++k) add(a, k % 2, k), add(b, k % 2, k);
  EXPECT_EQ(a.size(), b.size());
  core::Rng r1(3), r2(3);
  const auto x = a.sample(64, r1), y = b.sample(64, r2);
  EXPECT_TRUE(torch::equal(x.observations, y.observations));
  EXPECT_TRUE(torch::equal(x.rewards, y.rewards));
  EXPECT_TRUE(torch::equal(x.terminated, y.terminated));
  // A full ring is written whole and loads the same.
  algos::ReplayBuffer c({&ds[0], &ds[1]}, o, algos::ImitatorReward({}));
  load(c, saved(a));
  core::Rng r3(4), r4(4);
  EXPECT_TRUE(torch::equal(a.sample(64, r3).observations, c.sample(64, r4).observations));
}

// Checkpoints written before the change hold every ring at its full capacity: they still load.
TEST(ReplayBuffer, ACheckpointWithWholeRingsStillLoads) {
  const auto ds = demos(1);
  algos::ReplayOptions o;
  o.min_per_demo = 8;
  o.size = 0;
  o.demo_fraction = 0;
  algos::ReplayBuffer a({&ds[0]}, o, algos::ImitatorReward({}));
  auto obs = torch::zeros({8, 3});
  obs.select(1, 0).slice(0, 0, 3).fill_(7);  // 3 rows stored, 5 empty
  load(a, whole_ring(obs.reshape({-1}), 3, 3));
  EXPECT_EQ(a.size(), 3);
  core::Rng rng(5);
  const auto b = a.sample(16, rng);
  EXPECT_EQ(b.observations.select(1, 0).min().item<float>(), 7.f);  // never an empty row
}

// A cursor outside its ring (a damaged or foreign checkpoint) is refused, naming the key; it
// used to be taken as it was, and the next add wrote past the ring's end.
TEST(ReplayBuffer, ACheckpointWhoseCursorLiesOutsideTheRingIsRefused) {
  const auto ds = demos(1);
  algos::ReplayOptions o;
  o.min_per_demo = 8;
  o.size = 0;
  for (const auto& cursor :
       std::vector<std::pair<int64_t, int64_t>>{{5000, 3}, {3, 9}, {-1, 3}, {2, 3}, {3, -1}}) {
    algos::ReplayBuffer b({&ds[0]}, o, algos::ImitatorReward({}));
    try {  // whole rings, which every version reads: only the cursor is wrong
      load(b, whole_ring(torch::ones({24}), cursor.first, cursor.second));
      ADD_FAILURE() << "cursor " << cursor.first << ", " << cursor.second << " was taken";
    } catch (const core::Error& e) {
      EXPECT_EQ(e.field(), "replay/0/cursor") << e.what();
      EXPECT_NE(std::string(e.what()).find("capacity 8"), std::string::npos) << e.what();
    }
  }
}

// replay.per_demo: each demo keeps its own count whatever replay.size says (the public
// reference's 1e5 per task); rings grow as they fill, and a ring that grew past its first
// allocation, saved before it wrapped and loaded, goes on growing and then wraps at its capacity.
TEST(ReplayBuffer, PerDemoCapacityIsEachDemosOwnAndItsRingsGrowAsTheyFill) {
  const auto ds = demos(3);
  algos::ReplayOptions o;
  o.size = 30;  // split, it would be 1000 (min_per_demo) each
  o.per_demo = 3000;
  o.demo_fraction = 0.0;
  const std::vector<const core::Demo*> p{&ds[0], &ds[1], &ds[2]};
  algos::ReplayBuffer a(p, o, algos::ImitatorReward({}));
  EXPECT_EQ(a.capacity_per_demo(), 3000);
  for (int k = 0; k < 2500; ++k) add(a, 0, k);  // past the first 1024 rows and the second 2048
  EXPECT_EQ(a.size(), 2500);
  algos::ReplayBuffer b(p, o, algos::ImitatorReward({}));
  load(b, saved(a));
  for (int k = 2500; k < 3500; ++k) add(b, 0, k);  // wraps at 3000: rows 500..3499 remain
  EXPECT_EQ(b.size(), 3000);
  core::Rng rng(4);
  const auto batch = b.sample(3000, rng, false, 1);
  EXPECT_GE(batch.observations.select(1, 0).min().item<float>(), 500.f);
  EXPECT_GE(batch.observations.select(1, 0).max().item<float>(), 3400.f);

  o.per_demo = -1;
  EXPECT_THROW(algos::ReplayBuffer(p, o, algos::ImitatorReward({})), core::Error);
}
