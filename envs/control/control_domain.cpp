#include "envs/control/control_domain.h"

#include "envs/control/control_suite.h"

namespace itorl::envs {
namespace {
// control/reacher's presets (every size): τ of the velocity features, in s, and R_Itor's
// feature scale (0.1 m features / 5 = 2 cm).
constexpr double kReacherVelocityHorizon = 0.1;
constexpr double kReacherFeatureScale = 5.0;
}  // namespace

Domain control_domain() {
  Domain d;
  d.name = "control";
  d.description =
      "Gymnasium v5's Reacher and Pusher on MuJoCo, the goal hidden from the actor (paper Sec. "
      "5.6, App. D.3)";
  const std::pair<const char*, const char*> suites[] = {
      {"reacher", "bring a two-link arm's fingertip to a target only the demo shows"},
      {"pusher", "push the object to a goal only the demo shows, with a 7-joint arm"}};
  for (const auto& [name, description] : suites) {
    SuiteEntry s;
    s.label = name;
    s.name = std::string("control/") + name;
    s.description = description;
    d.suites.push_back(s);
  }
  d.defaults = ControlOptions{};
  d.presets = {"paper", "medium", "small", "tiny"};
  d.preset = [](const std::string& name, const std::string& preset) {
    // The paper's robot tasks' sizes (Table 2): 60 demos to train on, 240 held out. "medium":
    // the count at which the imitator reads new demos within this machine's hour
    // (benchmarks/RESULTS.md, issue 45 item 6: Reacher's held-out success 0.68 / 0.945 / 0.968
    // at 60 / 240 / 960 training targets), with 400 held out. "small" a quick look, "tiny" the
    // tests.
    int train = 60, held_out = 240;
    if (preset == "medium") train = 960, held_out = 400;
    if (preset == "small") train = 30, held_out = 40;
    if (preset == "tiny") train = 3, held_out = 2;
    nlohmann::json out = robot_task_preset(train, held_out, 200.0);  // Table 4: α = 200
    if (name == "control/reacher") {
      // R_Itor must tell a fingertip stopped 2 cm short from one on the target (benchmarks/
      // RESULTS.md, the aim runs of issue 13): the fingertip's velocity joins its position, and
      // distances are measured in 2 cm, the success tolerance, instead of the features' dm.
      out["control"] = {{"reacher_velocity_horizon", kReacherVelocityHorizon}};
      out["reward"]["feature_scale"] = kReacherFeatureScale;
    } else {
      // R_Itor in normalised units (issue 45, fix 3): torques in [-2, 2] measured in their
      // half-range, the fingertip and the object each one group.
      out["reward"]["normalize"] = true;
    }
    return out;
  };
  d.make = [](const SuiteOptions& suite, const nlohmann::json& section) {
    return std::make_unique<ControlSuite>(suite, section.get<ControlOptions>());
  };
  return d;
}

}  // namespace itorl::envs
