#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "algos/run_networks.h"
#include "algos/trainer.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/metrics.h"
#include "core/tfevents.h"
#include "envs/registry.h"
#include "experiment/config_schema.h"
#include "tests/test_support.h"
#include "tests/trainer_fixture.h"

using namespace itorl;

namespace {

nlohmann::json config(int64_t env_steps, std::vector<std::string> extra = {}) {
  return itorl::testing::tiny_train_config(env_steps, std::move(extra));
}
std::shared_ptr<core::DemoSet> demos(const nlohmann::json& c) {
  return itorl::testing::config_demos(c);
}
std::vector<std::vector<double>> comparable(const std::string& path) {
  return itorl::testing::comparable_metrics(path);
}

// Every row and column but the timings equal (nan where nan).
void expect_same_metrics(const std::string& a_path, const std::string& b_path) {
  const auto a = comparable(a_path), b = comparable(b_path);
  ASSERT_EQ(a.size(), b.size()) << a_path << " against " << b_path;
  for (size_t r = 0; r < a.size(); ++r)
    for (size_t c = 0; c < a[r].size(); ++c) {
      if (std::isnan(a[r][c])) {
        EXPECT_TRUE(std::isnan(b[r][c])) << b_path << " row " << r << " column " << c;
      } else {
        EXPECT_EQ(a[r][c], b[r][c]) << b_path << " row " << r << " column " << c;
      }
    }
}

}  // namespace

TEST(Trainer, ResumedRunReproducesTheUninterruptedRunExactly) {
  itorl::testing::TempDir dir;
  const auto set = demos(config(240));
  {
    algos::Trainer whole(config(240), set, dir.file("whole"));
    whole.run();
  }
  {
    algos::Trainer first(config(160), set, dir.file("split"));
    first.run();  // ends with a checkpoint at 160 env steps
  }
  {
    algos::Trainer second(config(240), set, dir.file("split"));
    second.resume();
    EXPECT_EQ(second.env_steps(), 160);
    second.run();
  }
  ASSERT_EQ(comparable(dir.file("whole/metrics.csv")).size(), 3u);  // evaluations at 80, 160, 240
  expect_same_metrics(dir.file("whole/metrics.csv"), dir.file("split/metrics.csv"));
  EXPECT_EQ(core::read_file(dir.file("whole/eval/240.json")),
            core::read_file(dir.file("split/eval/240.json")));
}

// The fused layers (the default) and torch's path (actor.fused, critic.fused false) each train
// the same run twice with the same seed to the same metrics and evaluation, on one thread (the
// two paths compute the same function within 1e-5: tests/test_fused_layers.cpp).
TEST(Trainer, EitherLayerPathReproducesItsOwnRunExactly) {
  itorl::testing::TempDir dir;
  const auto set = demos(config(160));
  for (const std::string fused : {"true", "false"}) {
    SCOPED_TRACE("fused " + fused);
    const auto c = config(160, {"actor.fused=" + fused, "critic.fused=" + fused});
    for (const char* name : {"a", "b"}) {
      algos::Trainer t(c, set, dir.file(fused + name));
      t.run();
    }
    expect_same_metrics(dir.file(fused + "a/metrics.csv"), dir.file(fused + "b/metrics.csv"));
    EXPECT_EQ(core::read_file(dir.file(fused + "a/eval/160.json")),
              core::read_file(dir.file(fused + "b/eval/160.json")));
  }
  ASSERT_EQ(comparable(dir.file("truea/metrics.csv")).size(), 2u);  // evaluations at 80, 160
}

// critic.privileged keeps features in the replay and its checkpoints: a run split by a
// checkpoint still equals the run taken whole, and its critics take S + F inputs.
TEST(Trainer, APrivilegedCriticRunResumesToTheUninterruptedRun) {
  itorl::testing::TempDir dir;
  const std::vector<std::string> privileged{"critic.privileged=true"};
  const auto set = demos(config(160, privileged));
  ASSERT_GT(set->spec.feature_dim, 0);
  {
    algos::Trainer whole(config(160, privileged), set, dir.file("whole"));
    whole.run();
  }
  {
    algos::Trainer first(config(80, privileged), set, dir.file("split"));
    first.run();
  }
  {
    algos::Trainer second(config(160, privileged), set, dir.file("split"));
    second.resume();
    second.run();
  }
  expect_same_metrics(dir.file("whole/metrics.csv"), dir.file("split/metrics.csv"));
  // The critics take the features as inputs: wider first layers than without them.
  {
    algos::Trainer plain(config(160), set, dir.file("plain"));
    algos::Trainer seeing(config(160, privileged), set, dir.file("seeing"));
    EXPECT_GT(seeing.parameter_counts().second, plain.parameter_counts().second);
    EXPECT_EQ(seeing.parameter_counts().first, plain.parameter_counts().first);
  }
  // The critic section's framework key is not handed to the architecture, which would refuse it.
  EXPECT_EQ(algos::arch_options(config(160, privileged), "critic").count("privileged"), 0u);
  EXPECT_TRUE(algos::privileged_critic(config(160, privileged)));
  EXPECT_FALSE(algos::privileged_critic(config(160)));
}

namespace {
// Asks the trainer to stop (as SIGTERM does) once it has passed `at` env steps.
class StopAt : public algos::TrainHook {
 public:
  explicit StopAt(int64_t at) : at_(at) {}
  void after_iteration(const algos::TrainStatus& s) override {
    if (s.env_steps >= at_) algos::stop_requested().store(true);
  }

 private:
  int64_t at_;
};

}  // namespace

TEST(Trainer, SittingsEndedByTheirMinutesOrAStopRequestResumeToTheUninterruptedMetrics) {
  itorl::testing::TempDir dir;
  const auto set = demos(config(240));
  {
    algos::Trainer whole(config(240), set, dir.file("whole"));
    whole.run();
  }
  // Sittings of 30 ms each (`itorl train --minutes`): most end between two evaluations.
  int sittings = 0;
  for (bool first = true;; first = false) {
    algos::Trainer t(config(240), set, dir.file("timed"));
    if (!first) t.resume();
    t.limit_sitting(0.0005);
    t.run();
    ++sittings;
    if (t.finished()) break;
    ASSERT_LT(sittings, 2000);
  }
  EXPECT_GT(sittings, 2);
  // A stop request at 100 env steps, between the evaluations at 80 and 160.
  {
    algos::Trainer t(config(240), set, dir.file("stopped"));
    t.add_hook(std::make_shared<StopAt>(100));
    t.run();
    EXPECT_FALSE(t.finished());
  }
  algos::stop_requested().store(false);
  {
    algos::Trainer t(config(240), set, dir.file("stopped"));
    t.resume();
    t.run();
    EXPECT_TRUE(t.finished());
  }
  ASSERT_EQ(comparable(dir.file("whole/metrics.csv")).size(), 3u);  // at 80, 160, 240
  for (const char* run : {"timed", "stopped"}) {
    expect_same_metrics(dir.file("whole/metrics.csv"), dir.file(std::string(run) + "/metrics.csv"));
    EXPECT_EQ(core::read_file(dir.file("whole/eval/240.json")),
              core::read_file(dir.file(std::string(run) + "/eval/240.json")))
        << run;
  }
}

TEST(Trainer, RowsLoggedAfterTheCheckpointAreDroppedOnResume) {
  // A SIGKILL after an evaluation's row but before the checkpoint: the resumed run would log
  // that row again. The env_steps column decides (not the file's first column: actor_loss).
  itorl::testing::TempDir dir;
  const auto set = demos(config(160));
  {
    algos::Trainer first(config(160), set, dir.file("run"));
    first.run();  // rows at 80 and 160, a checkpoint at 160
  }
  const std::string metrics = dir.file("run/metrics.csv");
  core::MetricsWriter(metrics, core::MetricsWriter::Format::kCsv)
      .write({{"env_steps", 240}, {"actor_loss", 0.5}});  // the killed sitting's row
  ASSERT_EQ(core::read_metrics_csv(metrics).rows.size(), 3u);
  algos::Trainer second(config(320), set, dir.file("run"));
  second.resume();
  EXPECT_EQ(core::read_metrics_csv(metrics).column("env_steps"), (std::vector<double>{80, 160}));
}

TEST(Trainer, ARunStartedOverBeforeItsFirstCheckpointLogsOnlyItsOwnRowsAndEvents) {
  // A run killed before its first checkpoint is started again from nothing (itorl train
  // without --resume): what the first attempt logged must not stay in front of its rows.
  itorl::testing::TempDir dir;
  const auto set = demos(config(160));
  {
    algos::Trainer first(config(80), set, dir.file("run"));
    first.run();
  }
  std::filesystem::remove_all(dir.file("run/checkpoints"));
  {
    algos::Trainer again(config(160), set, dir.file("run"));
    again.run();
  }
  EXPECT_EQ(core::read_metrics_csv(dir.file("run/metrics.csv")).column("env_steps"),
            (std::vector<double>{80, 160}));
  std::vector<std::string> streams;
  for (const auto& e : std::filesystem::directory_iterator(dir.file("run/tb")))
    streams.push_back(e.path().string());
  ASSERT_EQ(streams.size(), 1u);
  std::vector<int64_t> scalar_steps;
  for (const auto& r : core::read_event_file(streams[0]))
    if (!r.values.empty() && r.values[0].kind == core::EventValue::Kind::kScalar)
      scalar_steps.push_back(r.step);
  EXPECT_EQ(scalar_steps, (std::vector<int64_t>{80, 160}));
}

TEST(Trainer, TensorboardOffWritesNoEventStream) {
  itorl::testing::TempDir dir;
  const auto c = config(80, {"train.tensorboard=false"});
  algos::Trainer t(c, demos(c), dir.file("run"));
  t.run();
  EXPECT_TRUE(std::filesystem::exists(dir.file("run/metrics.csv")));
  EXPECT_FALSE(std::filesystem::exists(dir.file("run/tb")));
}

TEST(Trainer, TruncatedOrMismatchedCheckpointIsRefused) {
  itorl::testing::TempDir dir;
  const auto set = demos(config(80));
  {
    algos::Trainer t(config(80), set, dir.file("run"));
    t.run();
  }
  const std::string ckpt = dir.file("run/checkpoints/latest.pt");
  ASSERT_TRUE(std::filesystem::exists(ckpt));
  {
    algos::Trainer other(config(160, {"actor.embed=32"}), set, dir.file("run"));
    try {
      other.resume();
      FAIL() << "a checkpoint of another architecture was accepted";
    } catch (const core::Error& e) {
      EXPECT_NE(std::string(e.what()).find(ckpt), std::string::npos) << e.what();
    }
  }
  std::filesystem::resize_file(ckpt, std::filesystem::file_size(ckpt) / 2);
  algos::Trainer t(config(160), set, dir.file("run"));
  try {
    t.resume();
    FAIL() << "a truncated checkpoint was accepted";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find(ckpt), std::string::npos) << e.what();
  }
}

TEST(Trainer, WritesMetricsEvalAndParameterCounts) {
  itorl::testing::TempDir dir;
  const auto c = config(80);
  algos::Trainer t(c, demos(c), dir.file("run"));
  const auto [actor, critic] = t.parameter_counts();
  EXPECT_GT(actor, 1000);
  EXPECT_GT(critic, 1000);
  const auto eval = t.run();
  for (const char* split : {"seen", "new_demo"}) {
    ASSERT_TRUE(eval.contains(split));
    EXPECT_GE(eval[split]["success"].get<double>(), 0.0);
  }
  const auto m = core::read_metrics_csv(dir.file("run/metrics.csv"));
  ASSERT_EQ(m.rows.size(), 1u);
  EXPECT_EQ(m.column("env_steps")[0], 80);
  EXPECT_GT(m.column("updates")[0], 0);
  EXPECT_TRUE(std::filesystem::exists(dir.file("run/eval/80.json")));
  // R_Itor's terms over the steps collected: a state and an action part, a clipped share.
  EXPECT_GE(m.column("itor_state")[0], 0.0);
  EXPECT_GT(m.column("itor_action")[0], 0.0) << "random warm-up actions differ from the demo's";
  const double clipped = m.column("itor_clipped")[0];
  EXPECT_TRUE(clipped >= 0 && clipped <= 1) << clipped;
}

TEST(Trainer, HooksRunAfterEveryIterationAndOnceAtTheEnd) {
  itorl::testing::TempDir dir;
  const auto c = config(120);  // 4 envs: 30 iterations; warm-up until 40
  struct Counting : algos::TrainHook {
    int iterations = 0, ends = 0;
    int64_t last_steps = 0;
    bool stopped = true;
    void after_iteration(const algos::TrainStatus& s) override {
      ++iterations;
      EXPECT_EQ(s.env_steps, s.env_steps_before + 4);
      last_steps = s.env_steps;
    }
    void at_end(const algos::TrainStatus& s) override {
      ++ends;
      stopped = s.stopped;
    }
  };
  auto hook = std::make_shared<Counting>();
  algos::Trainer t(c, demos(c), dir.file("run"));
  t.add_hook(hook);
  int gradient_calls = 0;
  bool had_gradients = true;
  t.set_gradient_hook([&](algos::Algorithm& algo) {
    ++gradient_calls;
    // Between the halves of an update: every parameter holds its gradient, none applied yet.
    for (const auto& p : algo.parameters()) had_gradients = had_gradients && p.grad().defined();
  });
  t.run();
  EXPECT_EQ(hook->iterations, 30);
  EXPECT_EQ(hook->last_steps, 120);
  EXPECT_EQ(hook->ends, 1);
  EXPECT_FALSE(hook->stopped);
  // Updates start once the warm-up's 40 steps are collected: iterations 10 to 30, one each.
  EXPECT_EQ(gradient_calls, 21);
  EXPECT_TRUE(had_gradients);
}

TEST(Trainer, GradientHookChangesWhatIsApplied) {
  // A hook that scales the gradients to zero (and no weight decay): the actor does not move.
  itorl::testing::TempDir dir;
  const auto c = config(80, {"sac.weight_decay=0", "train.eval_every=0"});
  const auto set = demos(c);
  auto first_actor_weight = [&](const std::string& run) {
    auto actor = algos::make_run_actor(c, *set);
    algos::load_actor(run + "/checkpoints/latest.pt", *actor);
    return actor->named_parameters()["head.weight"].clone();
  };
  algos::Trainer zeroed(c, set, dir.file("zeroed"));
  torch::Tensor initial;
  zeroed.set_gradient_hook([&](algos::Algorithm& algo) {
    for (auto& p : algo.parameters())
      if (p.grad().defined()) p.mutable_grad().zero_();
  });
  zeroed.checkpoint();
  initial = first_actor_weight(dir.file("zeroed")).clone();
  zeroed.run();
  EXPECT_TRUE(torch::equal(first_actor_weight(dir.file("zeroed")), initial));
  algos::Trainer plain(c, set, dir.file("plain"));
  plain.run();
  EXPECT_FALSE(torch::equal(first_actor_weight(dir.file("plain")), initial));
}
