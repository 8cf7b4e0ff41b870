// Per-dimension action bounds (envs::EnvSpec::action_low / action_high): the policy's tanh output
// is mapped into them, warm-up draws uniformly inside them, and an env whose bounds are not
// [-1, 1] receives actions that reach them. The env here is a domain registered by this test.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "algos/policy.h"
#include "algos/run_networks.h"
#include "algos/trainer.h"
#include "core/canvas.h"
#include "core/error.h"
#include "envs/registry.h"
#include "experiment/config_schema.h"
#include "models/networks.h"
#include "models/registry.h"
#include "tests/test_support.h"

using namespace itorl;

namespace {

// Every action any env of the test domain received, per dimension.
struct Seen {
  std::vector<float> low{INFINITY, INFINITY}, high{-INFINITY, -INFINITY};
  int64_t steps = 0;
};
Seen& seen() {
  static Seen s;
  return s;
}

// A point on a line; bounds [-2, 2] on x and [0, 1] on y.
class RecordingEnv : public envs::Env {
 public:
  RecordingEnv() {
    spec_.name = "bounds_test/line";
    spec_.observation_dim = 2;
    spec_.action_dim = 2;
    spec_.feature_dim = 2;
    spec_.feature_names = {"x", "y"};
    spec_.task_param_dim = 1;
    spec_.action_low = {-2.0, 0.0};
    spec_.action_high = {2.0, 1.0};
  }
  const envs::EnvSpec& spec() const override { return spec_; }
  Eigen::VectorXf reset(const envs::Task&, uint64_t) override {
    p_.setZero();
    steps_ = 0;
    return p_;
  }
  envs::StepResult step(const Eigen::Ref<const Eigen::VectorXf>& a) override {
    if (steps_ >= 10) throw core::Error("", "step", "ended");
    if (!a.allFinite()) throw core::Error("", "action", "non-finite");
    for (int i = 0; i < 2; ++i) {
      seen().low[i] = std::min(seen().low[i], a[i]);
      seen().high[i] = std::max(seen().high[i], a[i]);
      p_[i] += 0.01f * std::clamp<float>(a[i], spec_.action_low[i], spec_.action_high[i]);
    }
    ++seen().steps;
    envs::StepResult r;
    r.observation = p_;
    r.truncated = ++steps_ >= 10;
    return r;
  }
  Eigen::VectorXf features() const override { return p_; }
  const std::vector<float>& task_param() const override { return omega_; }
  int steps() const override { return steps_; }
  void render(core::Canvas&) const override {}

 private:
  envs::EnvSpec spec_;
  Eigen::VectorXf p_ = Eigen::VectorXf::Zero(2);
  std::vector<float> omega_{0.0f};
  int steps_ = 0;
};

class LineSuite : public envs::TaskSuite {
 public:
  explicit LineSuite(envs::SuiteOptions s) : s_(std::move(s)) {}
  const std::string& name() const override { return s_.name; }
  const envs::EnvSpec& spec() const override { return env_.spec(); }
  nlohmann::json env_options() const override { return nlohmann::json::object(); }
  std::unique_ptr<envs::Env> make_env() const override { return std::make_unique<RecordingEnv>(); }
  core::DemoSet generate(uint64_t, core::Progress*) const override {
    core::DemoSet set;
    set.spec.suite = s_.name;
    set.spec.observation_dim = set.spec.action_dim = set.spec.feature_dim = 2;
    set.spec.task_param_dim = 1;
    set.spec.feature_names = {"x", "y"};
    for (int i = 0; i < s_.train_demos_per_map + s_.new_demos_per_map; ++i) {
      core::Demo d = itorl::testing::straight_demo(5, 0, 0, 0.5f, 0.5f, 0.01f, 1);
      d.task.split = i < s_.train_demos_per_map ? core::kSplitTrain : core::kSplitNewDemo;
      set.demos.push_back(d);
    }
    return set;
  }
  core::Box picture_world() const override { return {-1, -1, 1, 1}; }
  void draw(core::Canvas&, const envs::Env&, const core::Demo&, const core::MatrixRF&,
            const std::string&) const override {}

 private:
  envs::SuiteOptions s_;
  RecordingEnv env_;
};

envs::Domain line_domain() {
  envs::Domain d;
  d.name = "bounds_test";
  d.suites = {{"bounds_test/line", "line", "a point on a line", {"seen", "new_demo"}}};
  d.presets = {"tiny"};
  d.preset = [](const std::string&, const std::string&) {
    return nlohmann::json{{"suite", {{"train_demos_per_map", 4}, {"new_demos_per_map", 1}}}};
  };
  d.make = [](const envs::SuiteOptions& s, const nlohmann::json&) {
    return std::make_unique<LineSuite>(s);
  };
  return d;
}
ITORL_REGISTER_DOMAIN(line_domain);

}  // namespace

TEST(ActionBounds, TanhIsMappedOntoEachDimensionsBounds) {
  models::ActionBounds b{{-2.0f, 0.0f}, {2.0f, 1.0f}};
  const torch::Tensor u = torch::tensor({{-30.0f, -30.0f}, {0.0f, 0.0f}, {30.0f, 30.0f}});
  const torch::Tensor a = models::squash(u, b);
  EXPECT_FLOAT_EQ(a[0][0].item<float>(), -2.0f);
  EXPECT_FLOAT_EQ(a[0][1].item<float>(), 0.0f);
  EXPECT_FLOAT_EQ(a[1][0].item<float>(), 0.0f);
  EXPECT_FLOAT_EQ(a[1][1].item<float>(), 0.5f);
  EXPECT_FLOAT_EQ(a[2][0].item<float>(), 2.0f);
  EXPECT_FLOAT_EQ(a[2][1].item<float>(), 1.0f);
}

TEST(ActionBounds, UnitBoundsLeaveTanhUnchangedBitForBit) {
  const torch::Tensor u = torch::randn({64, 3});
  EXPECT_TRUE(torch::equal(models::squash(u, {}), torch::tanh(u)));
  models::ActionBounds unit{{-1, -1, -1}, {1, 1, 1}};
  EXPECT_TRUE(unit.unit());
  EXPECT_TRUE(torch::equal(models::squash(u, unit), torch::tanh(u)));
}

TEST(ActionBounds, ASuiteWithoutValidBoundsIsRefused) {
  envs::EnvSpec spec;
  spec.observation_dim = spec.action_dim = spec.feature_dim = 2;
  spec.feature_names = {"x", "y"};
  EXPECT_THROW(envs::validate(spec, "test"), core::Error);  // no bounds
  spec.action_low = {-2, 0};
  spec.action_high = {2, 0};  // low == high on dimension 1
  EXPECT_THROW(envs::validate(spec, "test"), core::Error);
  spec.action_high = {2, 1};
  EXPECT_NO_THROW(envs::validate(spec, "test"));
}

TEST(EnvSpec, AFailureWordIsOneWordAndNoOtherOutcomes) {
  envs::EnvSpec spec;
  spec.observation_dim = spec.action_dim = spec.feature_dim = 2;
  spec.feature_names = {"x", "y"};
  spec.action_low = {-1, -1};
  spec.action_high = {1, 1};
  EXPECT_EQ(spec.failure, "failed") << "a domain that names none";
  EXPECT_NO_THROW(envs::validate(spec, "test"));
  for (const char* bad : {"", "Dead", "off table", "time_limit", "success", "ended"}) {
    spec.failure = bad;
    try {
      envs::validate(spec, "suite test");
      ADD_FAILURE() << "accepted failure word '" << bad << "'";
    } catch (const core::Error& e) {
      EXPECT_EQ(e.field(), "spec.failure") << bad;
      EXPECT_NE(e.message().find("suite test"), std::string::npos) << e.message();
    }
  }
  spec.failure = "dropped_2";
  EXPECT_NO_THROW(envs::validate(spec, "test"));
  envs::EnvSpec other = spec;
  other.failure = "dead";
  EXPECT_FALSE(envs::same_spec(spec, other)) << "episodes counted under another word";
}

TEST(ActionBounds, TrainingDrivesAnEnvToItsBoundsAndNeverPastThem) {
  itorl::testing::TempDir dir;
  const auto config = experiment::load_config("", {"suite.name=bounds_test/line",
                                                   "threads=1",
                                                   "train.envs=4",
                                                   "train.warmup_steps=400",
                                                   "train.env_steps=480",
                                                   "train.eval_every=0",
                                                   "train.checkpoint_every=0",
                                                   "eval.episodes=2",
                                                   "eval.envs=2",
                                                   "actor.embed=16",
                                                   "actor.heads=2",
                                                   "actor.encoder_layers=1",
                                                   "actor.cross_layers=1",
                                                   "actor.feed_forward=16",
                                                   "critic.embed=16",
                                                   "critic.heads=2",
                                                   "critic.encoder_layers=1",
                                                   "critic.cross_layers=1",
                                                   "critic.feed_forward=16",
                                                   "sac.batch_size=16",
                                                   "replay.min_per_demo=16"})
                          .values();
  const auto suite = envs::make_suite(config);
  const auto demos = std::make_shared<core::DemoSet>(suite->generate(0, nullptr));
  seen() = Seen{};
  algos::Trainer trainer(config, demos, dir.file("run"));
  trainer.run();
  EXPECT_GE(seen().steps, 480);
  // Uniform warm-up inside [-2, 2] × [0, 1]: 400 draws come close to every bound.
  EXPECT_LT(seen().low[0], -1.9f);
  EXPECT_GT(seen().high[0], 1.9f);
  EXPECT_LT(seen().low[1], 0.05f);
  EXPECT_GT(seen().high[1], 0.95f);
  EXPECT_GE(seen().low[0], -2.0f);
  EXPECT_LE(seen().high[0], 2.0f);
  EXPECT_GE(seen().low[1], 0.0f);
  EXPECT_LE(seen().high[1], 1.0f);
}

TEST(ActionBounds, PolicyActionsLieInsideTheBounds) {
  models::ModelSpec spec;
  spec.observation_dim = 2;
  spec.action_dim = 2;
  spec.task_param_dim = 1;
  spec.observation_mean = {0, 0};
  spec.observation_std = {1, 1};
  const auto config = experiment::load_config("", {"suite.name=bounds_test/line"}).values();
  auto actor =
      models::Registry::global().make_actor("da", spec, algos::arch_options(config, "actor"));
  const auto suite = envs::make_suite(config);
  const core::DemoSet set = suite->generate(0, nullptr);
  algos::DemoPolicy policy(*actor, algos::action_bounds(suite->spec()));
  policy.set_demos({&set.demos[0], &set.demos[1]});
  core::MatrixRF obs = core::MatrixRF::Random(2, 2) * 50.0f;
  for (int k = 0; k < 20; ++k) {
    const core::MatrixRF a = policy.act(obs, k % 2 == 0);
    for (int i = 0; i < a.rows(); ++i) {
      EXPECT_GE(a(i, 0), -2.0f);
      EXPECT_LE(a(i, 0), 2.0f);
      EXPECT_GE(a(i, 1), 0.0f);
      EXPECT_LE(a(i, 1), 1.0f);
    }
  }
}

// actor.action_scale (the public reference's 1.2 on the maze): the policy's box is the env's
// widened about its centre, so the policy reaches the env's bounds before its tanh saturates;
// the env clips. 1 (the default) is the env's box itself.
TEST(ActionBounds, AnActionScaleWidensThePolicysBoxAboutItsCentre) {
  const auto plain = experiment::load_config("", {"suite.name=bounds_test/line"}).values();
  const auto wide =
      experiment::load_config("", {"suite.name=bounds_test/line", "actor.action_scale=1.5"})
          .values();
  const auto suite = envs::make_suite(plain);
  EXPECT_EQ(algos::action_scale(plain), 1.0);
  EXPECT_EQ(algos::action_scale(wide), 1.5);
  EXPECT_EQ(algos::arch_options(wide, "actor").count("action_scale"), 0u);
  const torch::Tensor u = torch::tensor({{-30.0f, -30.0f}, {30.0f, 30.0f}});
  const torch::Tensor a = models::squash(u, algos::policy_bounds(suite->spec(), wide));
  EXPECT_FLOAT_EQ(a[0][0].item<float>(), -3.0f);  // [-2, 2] → [-3, 3]
  EXPECT_FLOAT_EQ(a[1][0].item<float>(), 3.0f);
  EXPECT_FLOAT_EQ(a[0][1].item<float>(), -0.25f);  // [0, 1] → [-0.25, 1.25]
  EXPECT_FLOAT_EQ(a[1][1].item<float>(), 1.25f);
  EXPECT_TRUE(torch::equal(models::squash(u, algos::policy_bounds(suite->spec(), plain)),
                           models::squash(u, algos::action_bounds(suite->spec()))));
  for (const char* bad : {"actor.action_scale=0.5", "actor.action_scale=11"}) {
    try {
      experiment::check_config(experiment::load_config("", {"suite.name=bounds_test/line", bad}));
      FAIL() << bad << " was accepted";
    } catch (const core::Error& e) {
      EXPECT_EQ(e.field(), "actor.action_scale") << bad;
    }
  }
}
