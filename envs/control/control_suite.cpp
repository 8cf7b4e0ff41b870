#include "envs/control/control_suite.h"

#include <algorithm>
#include <cstdio>

#include "core/canvas.h"
#include "core/data_files.h"
#include "core/demo_recorder.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/rng.h"

namespace itorl::envs {
namespace {

constexpr int kAttempts = 50;  // tasks drawn per demo before the expert is called broken

ControlKind kind_of(const std::string& name) {
  if (name == "control/reacher") return ControlKind::kReacher;
  if (name == "control/pusher") return ControlKind::kPusher;
  throw core::Error("", "suite.name",
                    "'" + name + "' is not a control suite (control/reacher, control/pusher)");
}

}  // namespace

PolicyExpertRequest control_expert_request(ControlKind kind, const std::string& path) {
  PolicyExpertRequest r;
  const std::string name = std::string("control/") + control_kind_name(kind);
  r.field = "control.pusher_expert";
  r.folder = path.empty() ? core::data_file(
                                std::string("experts/control_") + control_kind_name(kind), r.field)
                          : path;
  r.suite = name;
  r.method = "sac";
  r.required = {{"control", {{"reveal_goal", true}}}};
  r.why = "an expert sees the goal: the run must have control.reveal_goal true";
  ControlOptions revealed;
  revealed.reveal_goal = true;
  r.spec = control_spec(kind, revealed, name);
  return r;
}

namespace {
// The policy's observation size is the revealed observation's (load_policy_expert checked it
// against control_spec with the goal revealed).
class PolicyControlExpert : public ControlExpert {
 public:
  explicit PolicyControlExpert(std::unique_ptr<PolicyExpert> policy) : policy_(std::move(policy)) {}
  Eigen::VectorXf act(const ControlEnv& env) override {
    return policy_->act(env.revealed_observation());
  }

 private:
  std::unique_ptr<PolicyExpert> policy_;
};
}  // namespace

std::unique_ptr<ControlExpert> control_policy_expert(std::unique_ptr<PolicyExpert> policy) {
  return std::make_unique<PolicyControlExpert>(std::move(policy));
}

ControlSuite::ControlSuite(const SuiteOptions& suite, ControlOptions options)
    : suite_(suite), options_(std::move(options)), kind_(kind_of(suite.name)) {
  validate(suite_);
  validate(options_);
  if (suite_.maps != 1 || suite_.new_maps != 0)
    throw core::Error("", "suite.maps",
                      "a control suite has one world (suite.maps 1, suite.new_maps 0)");
  spec_ = control_spec(kind_, options_, suite_.name);
}

std::unique_ptr<Env> ControlSuite::make_env() const {
  return std::make_unique<ControlEnv>(kind_, options_, suite_.name);
}

std::unique_ptr<ControlExpert> ControlSuite::make_expert(uint64_t seed) const {
  if (kind_ == ControlKind::kReacher) return std::make_unique<ReacherExpert>();
  if (options_.pusher_expert == "random") return std::make_unique<RandomActions>(seed);
  const PolicyExpertRequest request = control_expert_request(kind_, options_.pusher_expert);
  return control_policy_expert(load_policy_expert(request));
}

bool ControlSuite::record_expert(ControlEnv& env, ControlExpert& expert, const core::TaskInfo& task,
                                 core::Demo* demo) const {
  Task t;
  t.info = task;
  const Eigen::VectorXf first = env.reset(t, 0);
  expert.begin(env);
  core::DemoRecorder recorder;
  recorder.begin(first, env.features(), env.sim().state());
  for (;;) {
    const Eigen::VectorXf a = expert.act(env);
    const StepResult r = env.step(a);
    recorder.step(a, r.reward, r.terminated, r.truncated, r.observation, env.features(),
                  env.sim().state());
    if (r.terminated || r.truncated) {
      if (!r.info.success && !expert.keeps_failures()) return false;
      break;
    }
  }
  *demo = recorder.finish(task);
  return true;
}

core::DemoSet ControlSuite::generate(uint64_t seed, core::Progress* progress) const {
  core::DemoSet set;
  set.spec = demo_set_spec(suite_.name, spec_, options_);
  ControlEnv env(kind_, options_, suite_.name);
  const std::unique_ptr<ControlExpert> expert = make_expert(core::Rng(seed).split(1u << 20).next());
  const core::Rng root(seed);
  const int train = suite_.train_demos_per_map, held_out = suite_.new_demos_per_map;
  int tried = 0, failed = 0;
  for (int i = 0; i < train + held_out; ++i) {
    // One stream per demo, so that sizes can change without changing the demos that remain.
    core::Rng rng = root.split(static_cast<uint64_t>(i));
    core::Demo demo;
    bool recorded = false;
    for (int attempt = 0; attempt < kAttempts && !recorded; ++attempt) {
      core::TaskInfo task;
      Eigen::Vector2d goal;
      env.draw_task(rng.next(), task.start, goal);
      task.goal = {goal.x(), goal.y()};
      task.task_param = {static_cast<float>(10 * goal.x()), static_cast<float>(10 * goal.y())};
      task.split = i < train ? core::kSplitTrain : core::kSplitNewDemo;
      ++tried;
      recorded = record_expert(env, *expert, task, &demo);
      if (!recorded) ++failed;
    }
    if (!recorded)
      throw core::Error("", "expert",
                        std::string("the ") + control_kind_name(kind_) + " expert failed " +
                            std::to_string(kAttempts) + " tasks in a row");
    set.demos.push_back(std::move(demo));
    if (progress) progress->advance();
  }
  char line[200];
  if (expert->keeps_failures())
    std::snprintf(line, sizeof line,
                  "%s: random actions, every episode kept (task carriers for plain RL, not "
                  "demonstrations to imitate)",
                  control_kind_name(kind_));
  else
    std::snprintf(line, sizeof line,
                  "%s expert: %d of %d tasks succeeded (%.1f %%); failed ones were redrawn",
                  control_kind_name(kind_), tried - failed, tried,
                  tried ? 100.0 * (tried - failed) / tried : 0.0);
  set.notes.push_back(line);
  return set;
}

namespace {
// The views' geometry: the top view's box, and the side view's x-z box, drawn to its right.
struct Views {
  core::Box top;
  double z_low, z_high, side_dx;
};
Views views(ControlKind kind) {
  if (kind == ControlKind::kReacher) return {{-0.3, -0.3, 0.3, 0.3}, -0.05, 0.1, 0.66};
  return {{-0.1, -0.7, 1.0, 0.4}, -0.35, 0.3, 1.16};
}
}  // namespace

core::Box ControlSuite::picture_world() const {
  const Views v = views(kind_);
  return {v.top.x0 - 0.02, v.top.y0 - 0.02, v.top.x1 + v.side_dx + 0.02, v.top.y1 + 0.08};
}

void ControlSuite::draw(core::Canvas& canvas, const Env& env, const core::Demo& demo,
                        const core::MatrixRF& path, const std::string& title) const {
  const auto* control = dynamic_cast<const ControlEnv*>(&env);
  if (!control)
    throw core::Error("", "draw", "a control suite draws a control env (one of make_env())");
  const Views v = views(kind_);
  // The side view (x, z): x shifted right, its z range mapped onto the top view's height.
  const double scale = (v.top.y1 - v.top.y0) / (v.z_high - v.z_low);
  const auto side = [&](double x, double z) {
    return core::Point{x + v.side_dx, v.top.y0 + (z - v.z_low) * scale};
  };
  canvas.clear();
  control->render(canvas);  // the top view
  canvas.rect({v.top.x0 + v.side_dx, v.top.y0, v.top.x1 + v.side_dx, v.top.y1},
              {0.96, 0.96, 0.96, 1}, core::colors::kGray);
  const Eigen::Vector3d tip = control->tip();
  canvas.circle(side(tip.x(), tip.z()), 4.0, {0.0, 0.4, 0.6, 1});
  if (kind_ == ControlKind::kPusher) {
    const Eigen::Vector3d o = control->effector();
    canvas.circle(side(o.x(), o.z()), 6.0, core::colors::kBlack);
    canvas.line(side(v.top.x0, -0.325), side(v.top.x1, -0.325), {0.55, 0.45, 0.35, 1}, 2.0);
  }
  // Paths from the features (decimetres): columns 0-2 the tip (Reacher: x, y only, then its
  // velocity part), Pusher's 3-5 the object. Red line: the demo; blue dots: the agent.
  const auto draw_path = [&](const core::MatrixRF& f, int column, bool line) {
    const Eigen::Index n = f.rows();
    // Reacher's columns 2-3, when present, are its velocity part, not a height.
    const bool has_z = kind_ == ControlKind::kPusher && f.cols() >= column + 3;
    for (Eigen::Index t = 0; t < n; ++t) {
      const double u = n > 1 ? static_cast<double>(t) / (n - 1) : 0.0;  // lighter later
      const double x = f(t, column) / 10, y = f(t, column + 1) / 10,
                   z = has_z ? f(t, column + 2) / 10 : 0.01;
      if (line && t + 1 < n) {
        const core::Color c{0.85, 0.1 + 0.6 * u, 0.1 + 0.6 * u, 1};
        const double x1 = f(t + 1, column) / 10, y1 = f(t + 1, column + 1) / 10,
                     z1 = has_z ? f(t + 1, column + 2) / 10 : 0.01;
        canvas.line({x, y}, {x1, y1}, c, 2.0);
        canvas.line(side(x, z), side(x1, z1), c, 2.0);
      } else if (!line) {
        const core::Color c{0.1 + 0.6 * u, 0.25 + 0.5 * u, 0.9, 1};
        canvas.circle({x, y}, 2.5, c);
        canvas.circle(side(x, z), 2.5, c);
      }
    }
  };
  const int tip_columns = kind_ == ControlKind::kReacher ? 2 : 3;
  if (demo.features.cols() >= tip_columns) draw_path(demo.features, 0, true);
  if (kind_ == ControlKind::kPusher && demo.features.cols() >= 6) draw_path(demo.features, 3, true);
  if (path.rows() > 1 && path.cols() >= tip_columns) {
    draw_path(path, 0, false);
    if (kind_ == ControlKind::kPusher && path.cols() >= 6) draw_path(path, 3, false);
  }
  canvas.text_fitted({v.top.x0, v.top.y1 + 0.02}, title, std::max(10.0, canvas.width() / 60.0),
                     canvas.width() * 0.96);
}

}  // namespace itorl::envs
