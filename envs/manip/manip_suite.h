#pragma once
// envs::ManipSuite: the manipulation suites manip/grasp, manip/grasp_blocked (grasp with the way
// blocked at execution), manip/stack, manip/collect and manip/multi (the three tasks mixed, one
// state size). Tasks are drawn from the suite's seed, the scripted expert records each; a task the
// expert fails is redrawn, and the rate it succeeded at is reported (DemoSet::notes).

#include "envs/manip/manip_env.h"
#include "envs/task_suite.h"

namespace itorl::envs {

class ManipSuite : public TaskSuite {
 public:
  ManipSuite(const SuiteOptions& suite, ManipOptions options);

  const std::string& name() const override { return suite_.name; }
  const EnvSpec& spec() const override { return spec_; }
  nlohmann::json env_options() const override { return options_; }
  std::unique_ptr<Env> make_env() const override;
  core::DemoSet generate(uint64_t seed, core::Progress* progress) const override;
  /// A top view (the table) and a side view (x-z) beside it, a line above for the title.
  core::Box picture_world() const override;
  /// Both views: the table, the objects as they are in `env`, the target, the demo's palm path
  /// (red, lighter later) and where the demo left the objects (red outlines), the agent's palm
  /// path (blue dots, lighter later).
  void draw(core::Canvas& canvas, const Env& env, const core::Demo& demo,
            const core::MatrixRF& path, const std::string& title) const override;

  /// The kinds this suite draws (one, or all three for manip/multi).
  const std::vector<ManipKind>& kinds() const { return kinds_; }
  /// Draws a task of `kind` (no demo yet).
  core::TaskInfo draw_task(ManipKind kind, core::Rng& rng) const;
  /// Records the expert on `task`; false (and no demo) if it did not succeed.
  bool record_expert(ManipEnv& env, const core::TaskInfo& task, core::Demo* demo) const;

 private:
  SuiteOptions suite_;
  ManipOptions options_;
  EnvSpec spec_;
  std::vector<ManipKind> kinds_;
  bool blocked_ = false;  ///< manip/grasp_blocked
};

/// The kind of "manip/<grasp|grasp_blocked|stack|collect|multi>"; false if it is not a
/// manipulation suite (multi: *multi set; grasp_blocked: *blocked set, if given).
bool parse_manip_name(const std::string& name, ManipKind* kind, bool* multi,
                      bool* blocked = nullptr);

}  // namespace itorl::envs
