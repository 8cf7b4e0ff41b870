// The conformance check (envs/conformance.h) on every registered suite at its tiny preset: a
// new domain is held to envs/env.h's contract without a test of its own. And the check itself:
// envs that break one promise each must fail the check that names it.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#ifdef ITORL_WITH_TORCH
#include "algos/run_expert.h"
#endif
#include "core/canvas.h"
#include "core/error.h"
#include "core/rng.h"
#include "envs/conformance.h"
#include "envs/registry.h"
#include "tests/test_support.h"

using namespace itorl;

namespace {

class Conformance : public ::testing::TestWithParam<std::string> {};

std::string suite_case_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string s = info.param;
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

// What a broken env gets wrong.
enum class Flaw {
  kNone,
  kAcceptsNan,        // step() takes a NaN
  kStepsAfterTheEnd,  // no Error once the episode ended
  kNoClipping,        // actions beyond the bounds move further
  kRandomPerEnv,      // each env object draws its own noise: replay in a fresh env differs
  kNanReward,         // reward NaN at the second step
  kWrongRestore,      // start_state() lands next to the demo's state
  kIgnoresNoise,      // start_state() returns the demo's state whatever the noise
  kDrawsNothing,      // draw() leaves the canvas blank
  kBadBounds,         // action_high below action_low
};

// A point on a plane; demos move +0.1 in x for 5 steps. Honest unless given a flaw.
class ToyEnv : public envs::Env {
 public:
  explicit ToyEnv(Flaw flaw) : flaw_(flaw) {
    spec_.observation_dim = 2;
    spec_.action_dim = 2;
    spec_.feature_dim = 2;
    spec_.feature_names = {"x", "y"};
    spec_.task_param_dim = 1;
    spec_.action_low = {-1, -1};
    spec_.action_high = {1, flaw == Flaw::kBadBounds ? -2.0 : 1.0};
    static int objects = 0;
    noise_ = flaw == Flaw::kRandomPerEnv ? 1e-3f * static_cast<float>(++objects) : 0.0f;
  }
  const envs::EnvSpec& spec() const override { return spec_; }
  Eigen::VectorXf reset(const envs::Task& task, uint64_t) override {
    const auto& s = task.start.empty() ? task.info.start : task.start;
    p_ = Eigen::Vector2f(static_cast<float>(s[0]), static_cast<float>(s[1]));
    steps_ = 0;
    done_ = false;
    return p_;
  }
  envs::StepResult step(const Eigen::Ref<const Eigen::VectorXf>& a) override {
    if (done_ && flaw_ != Flaw::kStepsAfterTheEnd) throw core::Error("", "step", "ended");
    if (!a.allFinite() && flaw_ != Flaw::kAcceptsNan) throw core::Error("", "action", "NaN");
    for (int i = 0; i < 2; ++i)
      p_[i] += 0.1f * (flaw_ == Flaw::kNoClipping ? a[i] : std::clamp(a[i], -1.0f, 1.0f)) + noise_;
    envs::StepResult r;
    r.observation = p_;
    r.reward = flaw_ == Flaw::kNanReward && steps_ == 1 ? NAN : 0.0;
    r.truncated = ++steps_ >= 8;
    done_ = r.truncated;
    return r;
  }
  Eigen::VectorXf features() const override { return p_; }
  const std::vector<float>& task_param() const override { return omega_; }
  int steps() const override { return steps_; }
  void render(core::Canvas& canvas) const override {
    canvas.circle({p_[0], p_[1]}, 4, core::colors::kRed);
  }
  std::vector<double> start_state(const core::Demo& demo, int step, double noise,
                                  core::Rng& rng) const override {
    const double off = flaw_ == Flaw::kWrongRestore ? 0.05 : 0.0;
    const double dx = noise > 0 && flaw_ != Flaw::kIgnoresNoise ? noise * rng.normal() : 0.0;
    return {demo.features(step, 0) + off + dx, demo.features(step, 1)};
  }

 private:
  Flaw flaw_;
  envs::EnvSpec spec_;
  Eigen::Vector2f p_ = Eigen::Vector2f::Zero();
  std::vector<float> omega_{0.0f};
  float noise_ = 0;
  int steps_ = 0;
  bool done_ = true;
};

class ToySuite : public envs::TaskSuite {
 public:
  explicit ToySuite(Flaw flaw) : flaw_(flaw), env_(flaw) {}
  const std::string& name() const override { return name_; }
  const envs::EnvSpec& spec() const override { return env_.spec(); }
  nlohmann::json env_options() const override { return nlohmann::json::object(); }
  std::unique_ptr<envs::Env> make_env() const override { return std::make_unique<ToyEnv>(flaw_); }
  core::DemoSet generate(uint64_t, core::Progress*) const override {
    core::DemoSet set;
    set.spec = envs::demo_set_spec(name_, spec(), env_options());
    for (int i = 0; i < 2; ++i)
      set.demos.push_back(itorl::testing::straight_demo(5, 0, 0.1f * i, 1, 0, 0.1f, 1));
    return set;
  }
  core::Box picture_world() const override { return {-1, -1, 1, 1}; }
  void draw(core::Canvas& canvas, const envs::Env& env, const core::Demo&, const core::MatrixRF&,
            const std::string&) const override {
    canvas.clear();
    if (flaw_ != Flaw::kDrawsNothing) env.render(canvas);
  }

 private:
  std::string name_ = "toy/plane";
  Flaw flaw_;
  ToyEnv env_;
};

std::vector<std::string> failed_checks(Flaw flaw) {
  const ToySuite suite(flaw);
  const auto report = envs::check_conformance(suite, suite.generate(0, nullptr));
  std::vector<std::string> out;
  for (const auto& f : report.failures) out.push_back(f.check);
  return out;
}

}  // namespace

TEST_P(Conformance, SuiteKeepsTheEnvContract) {
  const std::string name = GetParam();
  const auto suite = envs::make_preset_suite(
      name, envs::conformance_preset(envs::SuiteRegistry::global().domain_of(name)));
#ifdef ITORL_WITH_TORCH
  algos::install_policy_expert_loader();  // control/pusher records with the shipped policy
#else
  if (name == "control/pusher") GTEST_SKIP() << "its expert is a torch policy (a torch-free build)";
#endif
  const core::DemoSet demos = suite->generate(3, nullptr);
  const itorl::testing::TempDir dir;
  const std::string picture = dir.file("picture.png");
  const envs::ConformanceReport report = envs::check_conformance(*suite, demos, 5, picture);
  for (const auto& f : report.failures)
    ADD_FAILURE() << name << ": " << f.check << ": " << f.message;
  EXPECT_EQ(report.checks, 11);  // every check ran (none skipped after a failed spec)
  EXPECT_TRUE(std::filesystem::exists(picture));
}

INSTANTIATE_TEST_SUITE_P(EveryRegisteredSuite, Conformance,
                         ::testing::ValuesIn(envs::suite_names()), suite_case_name);

// Reacher's features have two layouts (fingertip only, or with its velocity x
// control.reacher_velocity_horizon): the registered case above runs the preset's, this the other.
TEST(Conformance, ReachersOtherFeatureLayoutKeepsTheEnvContract) {
  const std::string name = "control/reacher";
  nlohmann::json config = {{"suite", envs::SuiteOptions{}}};
  config["suite"]["name"] = name;
  const nlohmann::json preset = envs::suite_preset(name, "tiny");
  config["suite"].update(preset.at("suite"));
  const nlohmann::json options = preset.contains("control")
                                     ? preset["control"]
                                     : envs::SuiteRegistry::global().domain_of(name).defaults;
  const double tau = options.at("reacher_velocity_horizon").get<double>() > 0 ? 0.0 : 0.1;
  config["control"] = {{"reacher_velocity_horizon", tau}};
  const auto suite = envs::make_suite(config);
  EXPECT_EQ(suite->spec().feature_dim, tau > 0 ? 4 : 2);
  const envs::ConformanceReport report =
      envs::check_conformance(*suite, suite->generate(3, nullptr));
  for (const auto& f : report.failures) ADD_FAILURE() << f.check << ": " << f.message;
  EXPECT_EQ(report.checks, 11);
}

TEST(ConformanceCheck, AnHonestToyEnvPasses) { EXPECT_TRUE(failed_checks(Flaw::kNone).empty()); }

TEST(ConformanceCheck, EachBrokenPromiseFailsTheCheckThatNamesIt) {
  const std::pair<Flaw, const char*> cases[] = {
      {Flaw::kAcceptsNan, "non-finite actions refused"},
      {Flaw::kStepsAfterTheEnd, "no step after the end"},
      {Flaw::kNoClipping, "clipping"},
      {Flaw::kRandomPerEnv, "replay"},
      {Flaw::kNanReward, "dimensions and finiteness"},
      {Flaw::kWrongRestore, "restoring demo states"},
      {Flaw::kIgnoresNoise, "noisy training starts"},
      {Flaw::kDrawsNothing, "drawing"},
      {Flaw::kBadBounds, "spec"},
  };
  for (const auto& [flaw, check] : cases) {
    const auto failed = failed_checks(flaw);
    EXPECT_NE(std::find(failed.begin(), failed.end(), check), failed.end())
        << "flaw " << static_cast<int>(flaw) << " did not fail '" << check << "'";
  }
}
