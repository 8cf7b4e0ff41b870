#include "envs/manip/manip_domain.h"

#include "envs/manip/manip_suite.h"

namespace itorl::envs {

Domain manip_domain() {
  Domain d;
  d.name = "manip";
  d.description =
      "table-top manipulation with a two-finger gripper, physics through ODE (paper Sec. 5.6)";
  const std::pair<const char*, const char*> suites[] = {
      {"grasp",
       "pick the target box out of clutter and bring it to a point, touching nothing else"},
      {"grasp_blocked",
       "grasp, the way blocked at execution: a clutter box moved onto the demo's low carry path, "
       "to be carried over or around, touching nothing"},
      {"stack", "stack three boxes placed anywhere on the table"},
      {"collect", "put every box into the marked square"},
      {"multi", "grasp, stack and collect mixed: the demo alone says which"}};
  for (const auto& [name, description] : suites) {
    SuiteEntry s;
    s.label = name;
    s.name = std::string("manip/") + name;
    s.description = description;
    d.suites.push_back(s);
  }
  d.defaults = ManipOptions{};
  d.presets = {"paper", "medium", "small", "tiny"};
  d.preset = [](const std::string& name, const std::string& preset) {
    const bool multi = name == "manip/multi";
    // Paper App. D.2 / Table 2: 300 demos per task, 60 to train on and 240 held out; multi 100
    // per task, 20 of each to train on. "medium": the count at which the imitator reads new
    // demos within this machine's hour (benchmarks/RESULTS.md, issue 45 item 6: grasp's held-out
    // success 0.14 / 0.40 / 0.50 at 60 / 240 / 960 training demos), with 400 held out. "small"
    // a quick look, "tiny" the tests.
    int train = 60, held_out = 240;
    if (preset == "medium") train = 960, held_out = 400;
    if (preset == "small") train = 30, held_out = multi ? 60 : 40;
    if (preset == "tiny") train = 3, held_out = multi ? 3 : 2;
    nlohmann::json out = robot_task_preset(train, held_out, 200.0);  // Table 4: α = 200
    // R_Itor in normalised units (issue 45, fix 3): the palm, each cube and the fingers weigh
    // alike, and the gripper channel (action 3: opens for a > 0, closes otherwise) counts by what
    // it does.
    out["reward"]["normalize"] = true;
    out["reward"]["sign_actions"] = {3};
    return out;
  };
  d.make = [](const SuiteOptions& suite, const nlohmann::json& section) {
    return std::make_unique<ManipSuite>(suite, section.get<ManipOptions>());
  };
  return d;
}

}  // namespace itorl::envs
