// algos::evaluate: which demo each episode's policy is handed (its own, or with --demo-shift
// another task's), seen through a stub actor that records what it gets; starts offset from the
// demo's (--start-offset), seen through the demo-tracing policy.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "algos/evaluator.h"
#include "core/error.h"
#include "envs/registry.h"

namespace {
using namespace itorl;

// Records, for the first step after each encoding, how many samples start where the demo they
// were handed starts (the palm's x, y: a manipulation task's own, never perturbed at execution);
// acts with zero actions.
class RecordingActor : public models::Actor {
 public:
  explicit RecordingActor(int64_t action_dim) : action_dim_(action_dim) {}
  models::DemoContext encode(const models::DemoBatch&) override {
    fresh_ = true;
    return {};
  }
  models::PolicyOutput forward(const torch::Tensor& observations, const models::DemoContext&,
                               const models::DemoBatch& demos,
                               std::vector<torch::Tensor>*) override {
    const int64_t B = observations.size(0);
    if (fresh_) {
      for (int64_t b = 0; b < B; ++b) {
        const torch::Tensor first = demos.states[demos.index[b].item<int64_t>()][0].narrow(0, 0, 2);
        ++starts;
        if (torch::allclose(observations[b].narrow(0, 0, 2), first, 0, 1e-6)) ++in_handed_demo;
      }
      fresh_ = false;
    }
    return {torch::zeros({B, action_dim_}), torch::zeros({B, action_dim_})};
  }
  int starts = 0, in_handed_demo = 0;

 private:
  int64_t action_dim_;
  bool fresh_ = false;
};

struct Handed {
  int starts, in_handed_demo;
};

Handed evaluate_with_shift(int shift) {
  // Every grasp task starts the palm somewhere else (the cubes are perturbed at execution).
  const auto suite = envs::make_preset_suite("manip/grasp", "tiny");
  const core::DemoSet demos = suite->generate(3, nullptr);
  RecordingActor actor(suite->spec().action_dim);
  algos::EvalOptions options;
  options.episodes = 8;
  options.envs = 4;
  options.demo_shift = shift;
  const auto results = algos::evaluate(actor, *suite, demos, options, 1, "seen");
  EXPECT_EQ(results.at("seen").episodes, std::min<int>(8, demos.indices("train").size()));
  return {actor.starts, actor.in_handed_demo};
}

TEST(Evaluator, EachEpisodesPolicyIsHandedTheDemoOfItsOwnTask) {
  const Handed h = evaluate_with_shift(0);
  ASSERT_GT(h.starts, 1);
  EXPECT_EQ(h.in_handed_demo, h.starts);
}

TEST(Evaluator, DemoShiftHandsEveryEpisodeAnotherTasksDemo) {
  const Handed h = evaluate_with_shift(1);
  ASSERT_GT(h.starts, 1);
  EXPECT_EQ(h.in_handed_demo, 0);
  // Shifting by the split's size is no shift at all (cyclic).
  const auto suite = envs::make_preset_suite("manip/grasp", "tiny");
  const int n = static_cast<int>(suite->generate(3, nullptr).indices("train").size());
  const Handed cyclic = evaluate_with_shift(n);
  EXPECT_EQ(cyclic.in_handed_demo, cyclic.starts);
}

// The demo-tracing policy on a tiny preset's demos (seed 3), episodes run 4 at a time.
struct TrackOn {
  explicit TrackOn(const std::string& name)
      : suite(envs::make_preset_suite(name, "tiny")), demos(suite->generate(3, nullptr)) {
    options.envs = 4;
  }
  std::unique_ptr<envs::TaskSuite> suite;
  core::DemoSet demos;
  algos::TrackPolicy track;
  algos::EvalOptions options;
};

TEST(Evaluator, StartOffsetsAreReproducibleCountTheirSkippedDrawsAndMoveTheStart) {
  TrackOn t("maze/single/noobs/coord");
  auto& [suite, demos, track, options] = t;
  options.episodes = 40;
  const auto at_start = algos::evaluate(track, *suite, demos, options, 1, "seen");
  EXPECT_DOUBLE_EQ(at_start.at("seen").success, 1.0);  // on its demo, track retraces it
  EXPECT_FALSE(algos::to_json(at_start, 0)["seen"].contains("skipped_starts"));
  // A range of 20 around the centre: most draws land outside the [-12, 12]² world.
  options.start_offset = 20.0;
  const auto far = algos::evaluate(track, *suite, demos, options, 1, "seen");
  const auto again = algos::evaluate(track, *suite, demos, options, 1, "seen");
  const algos::SplitResult& r = far.at("seen");
  EXPECT_EQ(r.episodes, at_start.at("seen").episodes);
  EXPECT_LT(r.success, 1.0) << "far from its demo, blind tracking fails";
  EXPECT_GE(r.skipped_starts, r.episodes) << "a range of 20 lands outside about twice a start";
  EXPECT_DOUBLE_EQ(again.at("seen").success, r.success);
  EXPECT_DOUBLE_EQ(again.at("seen").length, r.length);
  EXPECT_EQ(again.at("seen").skipped_starts, r.skipped_starts);
  const nlohmann::json j = algos::to_json(far, 0);
  EXPECT_DOUBLE_EQ(j["seen"]["start_offset"].get<double>(), 20.0);
  EXPECT_EQ(j["seen"]["skipped_starts"].get<int>(), r.skipped_starts);
  // Evaluated in two parts (as two ranks do), the skipped draws add up to the whole's.
  auto a = algos::evaluate_sums(track, *suite, demos, options, 1, "seen", {0, 2});
  auto b = algos::evaluate_sums(track, *suite, demos, options, 1, "seen", {1, 2});
  EXPECT_EQ(a.at("seen").skipped_starts + b.at("seen").skipped_starts, r.skipped_starts);
  EXPECT_DOUBLE_EQ((a.at("seen").success + b.at("seen").success) / r.episodes, r.success);
  options.start_offset = -1;
  EXPECT_THROW(algos::evaluate(track, *suite, demos, options), core::Error);
}

TEST(Evaluator, EveryEpisodeIsRecordedWithHowItEndedAndHowFarAlongItsDemoItGot) {
  TrackOn t("maze/single/noobs/coord");
  auto& [suite, demos, track, options] = t;
  const std::vector<int> train = demos.indices("train");
  options.episodes = 12;
  const auto unrecorded = algos::evaluate(track, *suite, demos, options, 1, "seen");
  // Started on its demo, track retraces it exactly: every episode succeeds in T steps at the
  // demo's last state, having passed every step of it.
  std::vector<algos::EpisodeRecord> records;
  options.records = &records;
  const auto on_demo = algos::evaluate(track, *suite, demos, options, 1, "seen");
  const int n = on_demo.at("seen").episodes;
  ASSERT_EQ(static_cast<int>(records.size()), n);
  EXPECT_DOUBLE_EQ(on_demo.at("seen").success, unrecorded.at("seen").success);
  EXPECT_EQ(on_demo.at("seen").failed + on_demo.at("seen").time_limit, 0);
  for (int j = 0; j < n; ++j) {
    const algos::EpisodeRecord& e = records[static_cast<size_t>(j)];
    EXPECT_EQ(e.split, "seen");
    EXPECT_EQ(e.episode, j);
    EXPECT_NE(std::find(train.begin(), train.end(), e.demo), train.end()) << e.demo;
    const core::Demo& d = demos.demos[static_cast<size_t>(e.demo)];
    EXPECT_EQ(e.demo_steps, d.length());
    EXPECT_EQ(e.map_id, d.task.map_id);
    EXPECT_EQ(e.outcome, "success");
    EXPECT_EQ(e.steps, d.length());
    EXPECT_DOUBLE_EQ(e.reached, 1.0);
    EXPECT_LT(e.final_distance, 1e-4);
  }
  // Far from its demo it fails, and the records add up to the split's result.
  options.start_offset = 20.0;
  records.clear();
  const algos::SplitResult far =
      algos::evaluate(track, *suite, demos, options, 1, "seen").at("seen");
  ASSERT_EQ(static_cast<int>(records.size()), far.episodes);
  int success = 0, dead = 0, time_limit = 0, short_of_the_end = 0;
  double ret = 0;
  for (const auto& e : records) {
    success += e.outcome == "success";
    dead += e.outcome == "dead";
    time_limit += e.outcome == "time_limit";
    ret += e.ret;
    if (e.outcome != "success") {
      EXPECT_GT(e.final_distance, 0.0);
      short_of_the_end += e.reached < 1.0;
    }
  }
  EXPECT_LT(success, far.episodes);
  EXPECT_GT(short_of_the_end, 0) << "some failure stopped before its demo's last step";
  EXPECT_EQ(success, std::lround(far.success * far.episodes));
  EXPECT_EQ(far.failure, "dead") << "the maze names its failures";
  EXPECT_EQ(dead, far.failed);
  EXPECT_EQ(time_limit, far.time_limit);
  EXPECT_EQ(success + dead + time_limit, far.episodes) << "the maze ends an episode no other way";
  EXPECT_NEAR(ret / far.episodes, far.ret, 1e-9);
  const nlohmann::json j = algos::to_json({{"seen", far}}, 0);
  EXPECT_EQ(j["failure"], "dead");
  EXPECT_EQ(j["seen"]["dead"].get<int>(), far.failed);
  EXPECT_EQ(j["seen"]["time_limit"].get<int>(), far.time_limit);
  // In two parts (as two ranks evaluate), the records are the whole's, shared out.
  std::vector<algos::EpisodeRecord> a, b;
  options.records = &a;
  const auto part_a = algos::evaluate_sums(track, *suite, demos, options, 1, "seen", {0, 2});
  options.records = &b;
  const auto part_b = algos::evaluate_sums(track, *suite, demos, options, 1, "seen", {1, 2});
  EXPECT_EQ(part_a.at("seen").failed + part_b.at("seen").failed, far.failed);
  EXPECT_EQ(part_a.at("seen").time_limit + part_b.at("seen").time_limit, far.time_limit);
  a.insert(a.end(), b.begin(), b.end());
  std::sort(a.begin(), a.end(), [](const auto& x, const auto& y) { return x.episode < y.episode; });
  ASSERT_EQ(a.size(), records.size());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].episode, records[k].episode);
    EXPECT_EQ(a[k].outcome, records[k].outcome);
    EXPECT_EQ(a[k].steps, records[k].steps);
    EXPECT_DOUBLE_EQ(a[k].reached, records[k].reached);
  }
}

TEST(Evaluator, AnEpisodesEndIsMeasuredToTheOtherTrainingDemosOfItsMap) {
  // 3 maps × 3 training demos, 1 new demo per map, 1 new map of 2 demos.
  TrackOn t("maze/multi/noobs/coord");
  auto& [suite, demos, track, options] = t;
  std::vector<algos::EpisodeRecord> records;
  options.records = &records;
  const auto results = algos::evaluate(track, *suite, demos, options);
  ASSERT_EQ(results.size(), 3u);
  const std::vector<int> train = demos.indices("train");
  int measured = 0, none = 0;
  for (const auto& e : records) {
    ASSERT_EQ(e.outcome, "success") << "track retraces every demo of a map without obstacles";
    // It ends where its demo ended: the distance to the others' ends is theirs to its end.
    const core::Demo& d = demos.demos[static_cast<size_t>(e.demo)];
    const Eigen::VectorXf end = d.features.row(d.length()).transpose();
    double expected = std::numeric_limits<double>::infinity();
    for (const int t : train) {
      const core::Demo& o = demos.demos[static_cast<size_t>(t)];
      if (t != e.demo && o.task.map_id == d.task.map_id)
        expected =
            std::min<double>(expected, (end - o.features.row(o.length()).transpose()).norm());
    }
    if (e.split == "new_map") {
      EXPECT_TRUE(std::isinf(expected)) << "a new map has no training demo";
      EXPECT_TRUE(std::isnan(e.other_end_distance)) << e.other_end_distance;
      ++none;
    } else {
      ASSERT_TRUE(std::isfinite(expected)) << e.split;
      EXPECT_NEAR(e.other_end_distance, expected, 1e-5) << e.split << " episode " << e.episode;
      EXPECT_GT(e.other_end_distance, 0.0) << "the map's demos end at different goals";
      ++measured;
    }
  }
  EXPECT_EQ(measured, 9 + 3);  // the seen and new_demo episodes
  EXPECT_EQ(none, 2);
}

TEST(Evaluator, AnEnvWithoutAPositionToOffsetRefusesAStartOffsetNamingTheKey) {
  const auto suite = envs::make_preset_suite("control/reacher", "tiny");
  const core::DemoSet demos = suite->generate(3, nullptr);
  algos::TrackPolicy track;
  algos::EvalOptions options;
  options.episodes = 2;
  options.start_offset = 0.1;
  try {
    algos::evaluate(track, *suite, demos, options);
    FAIL() << "control/reacher has no start offsets";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "eval.start_offset") << e.what();
    EXPECT_NE(std::string(e.what()).find("control/reacher"), std::string::npos) << e.what();
  }
}

}  // namespace

namespace {
// Plays the action of its demo's step nearest the observation and shows an attention that peaks
// exactly there (or, `at_first`, always at step 0): the diagnostic must count it as reading
// where the observation floor reads (or as reading step 0 only).
class NearestAttentionActor : public models::Actor {
 public:
  explicit NearestAttentionActor(bool at_first) : at_first_(at_first) {}
  models::DemoContext encode(const models::DemoBatch&) override { return {}; }
  models::PolicyOutput forward(const torch::Tensor& observations, const models::DemoContext&,
                               const models::DemoBatch& demos,
                               std::vector<torch::Tensor>* attention) override {
    const torch::Tensor states = demos.states.index_select(0, demos.index);  // (B, T, S)
    const torch::Tensor d = (states - observations.unsqueeze(1))
                                .pow(2)
                                .sum(2)
                                .masked_fill(demos.padding.index_select(0, demos.index),
                                             std::numeric_limits<float>::infinity());
    const torch::Tensor nearest = d.argmin(1, /*keepdim=*/true);  // (B, 1)
    const torch::Tensor peak = at_first_ ? torch::zeros_like(nearest) : nearest;
    if (attention) attention->push_back(torch::zeros_like(d).scatter_(1, peak, 1.0));
    const torch::Tensor actions = demos.actions.index_select(0, demos.index);  // (B, T, A)
    const torch::Tensor a =
        actions.gather(1, nearest.unsqueeze(2).expand({-1, 1, actions.size(2)})).squeeze(1);
    return {torch::atanh(a.clamp(-0.999, 0.999)), torch::zeros_like(a)};
  }

 private:
  bool at_first_;
};
}  // namespace

TEST(Evaluator, CountsHowOftenTheAttentionPeaksWhereTheObservationFloorReads) {
  const auto suite = envs::make_preset_suite("maze/single/noobs/coord", "tiny");
  const core::DemoSet demos = suite->generate(2, nullptr);
  algos::EvalOptions options;
  options.episodes = 6;
  options.envs = 3;
  for (const bool at_first : {false, true}) {
    NearestAttentionActor actor(at_first);
    const auto r = algos::evaluate(actor, *suite, demos, options, 1, "seen").at("seen");
    ASSERT_GT(r.episodes, 0);
    // Every step acted counts once: the episodes' lengths.
    EXPECT_EQ(r.attention_steps, static_cast<int64_t>(std::lround(r.length * r.episodes)));
    const double share = static_cast<double>(r.attention_at_observation) / r.attention_steps;
    if (at_first) {
      EXPECT_LT(share, 0.5) << "step 0 is the nearest only near the start";
    } else {
      EXPECT_GE(share, 0.99);
      // On the coordinate maze the observation holds x, y: the feature pick agrees nearly always.
      EXPECT_GT(static_cast<double>(r.attention_at_features) / r.attention_steps, 0.5);
    }
    const nlohmann::json j = algos::to_json({{"seen", r}}, 0);
    EXPECT_TRUE(j["seen"].contains("attention_at_observation")) << j.dump();
  }
  // A policy without attention (track) reports none.
  algos::TrackPolicy track;
  const auto t = algos::evaluate(track, *suite, demos, options, 1, "seen").at("seen");
  EXPECT_EQ(t.attention_steps, 0);
  EXPECT_FALSE(algos::to_json({{"seen", t}}, 0)["seen"].contains("attention_at_observation"));
}

TEST(Evaluator, FailuresAreCountedUnderTheEnvsWord) {
  algos::SplitResult r;
  r.episodes = 4;
  r.success = 0.25;
  r.failed = 2;
  r.time_limit = 1;
  r.failure = "dropped";
  const nlohmann::json j = algos::to_json({{"seen", r}, {"new_demo", r}}, 7);
  EXPECT_EQ(j["failure"], "dropped");
  for (const char* split : {"seen", "new_demo"}) {
    EXPECT_EQ(j[split]["dropped"].get<int>(), 2) << j.dump();
    EXPECT_FALSE(j[split].contains("dead")) << "no maze word in another domain's file";
    EXPECT_EQ(j[split]["time_limit"].get<int>(), 1);
  }
}
