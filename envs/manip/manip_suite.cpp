#include "envs/manip/manip_suite.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/canvas.h"
#include "core/demo_recorder.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/rng.h"
#include "envs/manip/manip_expert.h"

namespace itorl::envs {
namespace {

constexpr double kEdge = 0.05;  // objects and targets keep this far from the table's edges
constexpr int kDraws = 10000;   // rejection-sampling attempts per object before giving up
constexpr int kAttempts = 20;   // tasks drawn per demo before the expert is called broken
constexpr int kAfterPlan = 20;  // steps the expert waits for success after its plan

const std::vector<std::pair<const char*, ManipKind>>& kind_names() {
  static const std::vector<std::pair<const char*, ManipKind>> names{
      {"grasp", ManipKind::kGrasp}, {"stack", ManipKind::kStack}, {"collect", ManipKind::kCollect}};
  return names;
}

double chebyshev(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a - b).lpNorm<Eigen::Infinity>();
}

}  // namespace

bool parse_manip_name(const std::string& name, ManipKind* kind, bool* multi, bool* blocked) {
  if (name.rfind("manip/", 0) != 0) return false;
  const std::string task = name.substr(6);
  *multi = task == "multi";
  const bool is_blocked = name == kManipGraspBlocked;
  if (blocked) *blocked = is_blocked;
  if (*multi || is_blocked) {
    *kind = ManipKind::kGrasp;
    return true;
  }
  for (const auto& [n, k] : kind_names())
    if (task == n) {
      *kind = k;
      return true;
    }
  return false;
}

ManipSuite::ManipSuite(const SuiteOptions& suite, ManipOptions options)
    : suite_(suite), options_(options) {
  ManipKind kind = ManipKind::kGrasp;
  bool multi = false;
  if (!parse_manip_name(suite.name, &kind, &multi, &blocked_))
    throw core::Error("", "suite.name", "not a manipulation suite: '" + suite.name + "'");
  validate(options_);
  envs::validate(suite);
  if (suite.maps != 1 || suite.new_maps != 0)
    throw core::Error("", "suite.maps",
                      "a manipulation suite has one table: maps must be 1 and new_maps 0");
  if (multi)
    kinds_ = {ManipKind::kGrasp, ManipKind::kStack, ManipKind::kCollect};
  else
    kinds_ = {kind};
  spec_ = manip_spec(options_, suite.name);
}

std::unique_ptr<Env> ManipSuite::make_env() const {
  return std::make_unique<ManipEnv>(options_, suite_.name);
}

core::TaskInfo ManipSuite::draw_task(ManipKind kind, core::Rng& rng) const {
  const double s = options_.object_size;
  const double hx = options_.table_x / 2 - kEdge, hy = options_.table_y / 2 - kEdge;
  const int n = options_.objects;
  std::vector<Eigen::Vector2d> objects;
  ManipGoal goal;
  goal.kind = kind;
  // Draws a point in the box until `ok` holds for it.
  const auto sample = [&](double x0, double x1, double y0, double y1, auto ok) {
    for (int i = 0; i < kDraws; ++i) {
      const Eigen::Vector2d p(rng.uniform(x0, x1), rng.uniform(y0, y1));
      if (ok(p)) return p;
    }
    throw core::Error("", "manip",
                      "cannot place the objects of a " + std::string(manip_kind_name(kind)) +
                          " task on this table (too many or too large)");
  };
  // Apart from every object placed so far, and the fingers clear of it both ways.
  const auto apart = [&](const Eigen::Vector2d& p) {
    for (const auto& o : objects)
      if (chebyshev(o, p) < 1.5 * s || !manip_fingers_clear(o, p, s) ||
          !manip_fingers_clear(p, o, s))
        return false;
    return true;
  };
  switch (kind) {
    case ManipKind::kGrasp: {
      // The target, then clutter 6-11 cm around it, clear of the fingers descending on it.
      objects.push_back(sample(-hx + 0.1, hx - 0.1, -hy + 0.1, hy - 0.1,
                               [](const Eigen::Vector2d&) { return true; }));
      // grasp_blocked: the point first, far enough for a blocker on the way, and the clutter
      // clear of the low carry path to it as well.
      if (blocked_) {
        const Eigen::Vector2d p =
            sample(-hx + 0.05, hx - 0.05, -hy + 0.05, hy - 0.05, [&](const Eigen::Vector2d& q) {
              return (q - objects[0]).norm() >= kManipBlockedDrawPath;
            });
        goal.target = {p.x(), p.y(), rng.uniform(0.08, 0.16)};
      }
      for (int i = 1; i < n; ++i) {
        const Eigen::Vector2d centre = objects[0];
        for (int k = 0;; ++k) {
          if (k == kDraws) throw core::Error("", "manip", "cannot place the grasp task's clutter");
          const double angle = rng.uniform(0, 2 * M_PI), r = rng.uniform(0.06, 0.11);
          const Eigen::Vector2d p = centre + r * Eigen::Vector2d(std::cos(angle), std::sin(angle));
          bool ok = std::abs(p.x()) <= hx && std::abs(p.y()) <= hy;
          for (const auto& o : objects) ok = ok && chebyshev(o, p) >= 1.5 * s;
          ok = ok && manip_fingers_clear(centre, p, s);
          ok = ok && (!blocked_ || manip_carry_clear(centre, goal.target.head<2>(), p, s));
          if (ok) {
            objects.push_back(p);
            break;
          }
        }
      }
      goal.object = 0;
      if (!blocked_)
        goal.target = {rng.uniform(-hx + 0.05, hx - 0.05), rng.uniform(-hy + 0.05, hy - 0.05),
                       rng.uniform(0.08, 0.16)};
      break;
    }
    case ManipKind::kStack: {
      for (int i = 0; i < n; ++i) objects.push_back(sample(-hx, hx, -hy, hy, apart));
      goal.object = 0;
      goal.target = {objects[0].x(), objects[0].y(), s / 2};
      break;
    }
    case ManipKind::kCollect: {
      const double a = options_.area_half;
      const Eigen::Vector2d c =
          sample(-hx + a, hx - a, -hy + a, hy - a, [](const Eigen::Vector2d&) { return true; });
      for (int i = 0; i < n; ++i)
        objects.push_back(sample(-hx, hx, -hy, hy, [&](const Eigen::Vector2d& p) {
          return chebyshev(p, c) > a + s && apart(p);
        }));
      goal.object = -1;
      goal.target = {c.x(), c.y(), 0};
      break;
    }
  }
  core::TaskInfo t;
  t.map_id = 0;
  t.map_seed = rng.next();
  t.start = {rng.uniform(-0.1, 0.1), rng.uniform(-0.15, 0.15), options_.hover};
  for (const auto& o : objects) t.start.insert(t.start.end(), {o.x(), o.y()});
  t.goal = manip_goal_values(goal);
  t.task_param = manip_task_param(goal, n);
  return t;
}

bool ManipSuite::record_expert(ManipEnv& env, const core::TaskInfo& task, core::Demo* demo) const {
  Task t;
  t.info = task;
  const auto state = [&env] {
    const std::vector<double> s = env.world().state();
    return Eigen::Map<const Eigen::VectorXd>(s.data(), static_cast<Eigen::Index>(s.size())).eval();
  };
  const Eigen::VectorXf first = env.reset(t, 0);
  ManipExpert expert(manip_expert_plan(env));
  core::DemoRecorder recorder;
  recorder.begin(first, env.features(), state());
  bool success = false;
  int after_plan = 0;
  for (;;) {
    if (expert.done() && ++after_plan > kAfterPlan) break;
    const Eigen::VectorXf a = expert.act(env);
    const StepResult r = env.step(a);
    recorder.step(a, r.reward, r.terminated, r.truncated, r.observation, env.features(), state());
    if (r.terminated || r.truncated) {
      success = r.info.success;
      break;
    }
  }
  if (!success) return false;
  *demo = recorder.finish(task);
  return true;
}

core::DemoSet ManipSuite::generate(uint64_t seed, core::Progress* progress) const {
  core::DemoSet set;
  set.spec = demo_set_spec(suite_.name, spec_, options_);
  ManipEnv env(options_, suite_.name);
  const core::Rng root(seed);
  const int train = suite_.train_demos_per_map, held_out = suite_.new_demos_per_map;
  const int K = static_cast<int>(kinds_.size());
  std::vector<int> tried(3, 0), failed(3, 0);
  for (int i = 0; i < train + held_out; ++i) {
    const bool in_train = i < train;
    const ManipKind kind = kinds_[static_cast<size_t>((in_train ? i : i - train) % K)];
    // One stream per demo, so that sizes can change without changing the demos that remain.
    core::Rng rng = root.split(static_cast<uint64_t>(kind) + 1).split(static_cast<uint64_t>(i));
    core::Demo demo;
    bool recorded = false;
    for (int attempt = 0; attempt < kAttempts && !recorded; ++attempt) {
      core::TaskInfo task = draw_task(kind, rng);
      task.split = in_train ? core::kSplitTrain : core::kSplitNewDemo;
      ++tried[static_cast<size_t>(kind)];
      recorded = record_expert(env, task, &demo);
      if (!recorded) ++failed[static_cast<size_t>(kind)];
    }
    if (!recorded)
      throw core::Error("", "expert",
                        std::string("the ") + manip_kind_name(kind) + " expert failed " +
                            std::to_string(kAttempts) +
                            " tasks in a row (a bug, or manip options it cannot handle)");
    set.demos.push_back(std::move(demo));
    if (progress) progress->advance();
  }
  for (const auto& [name, kind] : kind_names()) {
    const size_t k = static_cast<size_t>(kind);
    if (tried[k] == 0) continue;
    char line[160];
    std::snprintf(line, sizeof line,
                  "%s expert: %d of %d tasks succeeded (%.1f %%); failed ones were redrawn", name,
                  tried[k] - failed[k], tried[k], 100.0 * (tried[k] - failed[k]) / tried[k]);
    set.notes.push_back(line);
  }
  return set;
}

core::Box ManipSuite::picture_world() const {
  const double hx = options_.table_x / 2, hy = options_.table_y / 2;
  return {-hx - 0.02, -hy - 0.02, hx + 0.06 + options_.table_x + 0.02, hy + 0.06};
}

void ManipSuite::draw(core::Canvas& canvas, const Env& env, const core::Demo& demo,
                      const core::MatrixRF& path, const std::string& title) const {
  const auto* manip = dynamic_cast<const ManipEnv*>(&env);
  if (!manip)
    throw core::Error("", "draw",
                      "a manipulation suite draws a manipulation env (one of make_env())");
  const double hx = options_.table_x / 2, hy = options_.table_y / 2, s = options_.object_size;
  // The side view (x, z): x shifted right of the top view, z = 0 at the top view's bottom edge.
  const double side_dx = options_.table_x + 0.06;
  const auto side = [&](double x, double z) { return core::Point{x + side_dx, -hy + z}; };
  canvas.clear();
  manip->render(canvas);  // the top view
  canvas.rect({-hx + side_dx, -hy - 0.01, hx + side_dx, -hy}, {0.55, 0.45, 0.35, 1});  // table
  const ManipWorld& w = manip->world();
  for (int i = 0; i < w.objects(); ++i) {
    const Eigen::Vector3d o = w.object(i);
    const core::Point a = side(o.x() - s / 2, o.z() - s / 2),
                      b = side(o.x() + s / 2, o.z() + s / 2);
    canvas.rect({a.x, a.y, b.x, b.y}, manip_object_color(manip->goal(), i), core::colors::kBlack);
  }
  const Eigen::Vector3d p = w.palm();
  const core::Point pa = side(p.x() - 0.01, p.z() - 0.05), pb = side(p.x() + 0.01, p.z() + 0.01);
  canvas.rect({pa.x, pa.y, pb.x, pb.y}, {0.2, 0.2, 0.2, 0.5}, core::colors::kBlack);
  if (manip->goal().kind == ManipKind::kGrasp) {
    const Eigen::Vector3d t = manip->goal().target;
    canvas.circle(side(t.x(), t.z()), 5.0, core::colors::kGreen);
  }
  // Paths: the palm's, from the features (decimetres). Red line: the demo; blue dots: the agent.
  const auto draw_path = [&](const core::MatrixRF& f, bool line) {
    const Eigen::Index n = f.rows();
    for (Eigen::Index t = 0; t < n; ++t) {
      const double u = n > 1 ? static_cast<double>(t) / (n - 1) : 0.0;  // lighter later
      const double x = f(t, 0) / 10, y = f(t, 1) / 10, z = f(t, 2) / 10;
      if (line && t + 1 < n) {
        const core::Color c{0.85, 0.1 + 0.6 * u, 0.1 + 0.6 * u, 1};
        const double x1 = f(t + 1, 0) / 10, y1 = f(t + 1, 1) / 10, z1 = f(t + 1, 2) / 10;
        canvas.line({x, y}, {x1, y1}, c, 2.0);
        canvas.line(side(x, z), side(x1, z1), c, 2.0);
      } else if (!line) {
        const core::Color c{0.1 + 0.6 * u, 0.25 + 0.5 * u, 0.9, 1};
        canvas.circle({x, y}, 2.5, c);
        canvas.circle(side(x, z), 2.5, c);
      }
    }
  };
  draw_path(demo.features, true);
  // Where the demo left the cubes: outlines in both views.
  if (demo.features.rows() > 0 && demo.features.cols() >= 3 + 3 * w.objects()) {
    const Eigen::Index last = demo.features.rows() - 1;
    const core::Color none{0, 0, 0, 0}, outline{0.85, 0.1, 0.1, 1};
    for (int i = 0; i < w.objects(); ++i) {
      const double x = demo.features(last, 3 + 3 * i) / 10, y = demo.features(last, 4 + 3 * i) / 10,
                   z = demo.features(last, 5 + 3 * i) / 10;
      canvas.rect({x - s / 2, y - s / 2, x + s / 2, y + s / 2}, none, outline);
      const core::Point a = side(x - s / 2, z - s / 2), b = side(x + s / 2, z + s / 2);
      canvas.rect({a.x, a.y, b.x, b.y}, none, outline);
    }
  }
  if (path.rows() > 1 && path.cols() >= 3) draw_path(path, false);
  canvas.text_fitted({-hx, hy + 0.015}, title, std::max(10.0, canvas.width() / 60.0),
                     canvas.width() * 0.96);
}

}  // namespace itorl::envs
