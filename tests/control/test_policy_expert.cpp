// envs/policy_expert.h: the domain-neutral seam through which a domain gets a trained policy as
// its expert. Without a loader the request is refused naming its field; an installed loader gets
// the domain's request (control/pusher's: a sac run on control/pusher with the goal revealed,
// acting on the revealed observation) and the domain acts through what it returns.
#include <gtest/gtest.h>

#include "core/error.h"
#include "envs/control/control_suite.h"
#include "envs/policy_expert.h"

using namespace itorl;

namespace {
// A constant action on observations of the request's size; remembers the last one's size.
class FixedPolicy : public envs::PolicyExpert {
 public:
  FixedPolicy(int observation_dim, int action_dim)
      : observation_dim_(observation_dim), action_(Eigen::VectorXf::Constant(action_dim, 0.5f)) {}
  int observation_dim() const override { return observation_dim_; }
  Eigen::VectorXf act(const Eigen::VectorXf& observation) override {
    last_size = static_cast<int>(observation.size());
    return action_;
  }
  static inline int last_size = 0;

 private:
  int observation_dim_;
  Eigen::VectorXf action_;
};

// Every test leaves no loader behind, whatever it installed.
struct NoLoaderAfter {
  ~NoLoaderAfter() { envs::set_policy_expert_loader(nullptr); }
};
}  // namespace

TEST(PolicyExpert, WithoutALoaderTheRequestIsRefusedNamingItsField) {
  const NoLoaderAfter reset;
  envs::set_policy_expert_loader(nullptr);
  envs::PolicyExpertRequest r;
  r.field = "control.pusher_expert";
  r.suite = "control/pusher";
  try {
    envs::load_policy_expert(r);
    FAIL() << "loaded without a loader";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "control.pusher_expert");
    EXPECT_NE(std::string(e.what()).find("install_policy_expert_loader"), std::string::npos);
  }
}

TEST(PolicyExpert, ThePushersRequestReachesTheLoaderAndItsPolicyActsOnTheRevealedObservation) {
  const NoLoaderAfter reset;
  envs::PolicyExpertRequest seen;
  envs::set_policy_expert_loader([&](const envs::PolicyExpertRequest& r) {
    seen = r;
    return std::make_unique<FixedPolicy>(r.spec.observation_dim, r.spec.action_dim);
  });
  const envs::PolicyExpertRequest request =
      envs::control_expert_request(envs::ControlKind::kPusher, "/some/policy");
  auto expert = envs::control_policy_expert(envs::load_policy_expert(request));
  EXPECT_EQ(seen.folder, "/some/policy");
  EXPECT_EQ(seen.suite, "control/pusher");
  EXPECT_EQ(seen.method, "sac");
  EXPECT_EQ(seen.required, (nlohmann::json{{"control", {{"reveal_goal", true}}}}));
  EXPECT_EQ(seen.spec.observation_dim, 23);  // Gymnasium's: the goal revealed
  envs::ControlEnv env(envs::ControlKind::kPusher, envs::ControlOptions{}, "control/pusher");
  env.reset(envs::Task{}, 3);
  const Eigen::VectorXf a = expert->act(env);
  EXPECT_EQ(FixedPolicy::last_size, 23);  // the revealed observation, not the hidden-goal one
  EXPECT_EQ(a.size(), 7);
  envs::set_policy_expert_loader(
      [](const envs::PolicyExpertRequest&) { return std::unique_ptr<envs::PolicyExpert>(); });
  EXPECT_THROW(envs::load_policy_expert(request), core::Error);  // it loaded nothing
  // A policy of another observation size (the hidden-goal one) is refused naming the field.
  envs::set_policy_expert_loader([](const envs::PolicyExpertRequest& r) {
    return std::make_unique<FixedPolicy>(20, r.spec.action_dim);
  });
  try {
    envs::load_policy_expert(request);
    FAIL() << "a 20-value policy loaded for the 23-value revealed observation";
  } catch (const core::Error& e) {
    EXPECT_EQ(e.field(), "control.pusher_expert");
  }
}
