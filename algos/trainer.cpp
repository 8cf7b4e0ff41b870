#include "algos/trainer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>

#include "algos/bc.h"
#include "algos/collector.h"
#include "algos/methods.h"
#include "algos/policy.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/metrics.h"
#include "core/progress.h"
#include "core/rng.h"
#include "envs/registry.h"
#include "models/registry.h"

namespace itorl::algos {
namespace fs = std::filesystem;

std::atomic<bool>& stop_requested() {
  static std::atomic<bool> flag{false};
  return flag;
}

namespace {

// Calls `action` when the env steps cross a multiple of `every`, and once at the end: always
// (kAlways), or unless the loop was stopped or the action just ran at that step (kIfNew).
class PeriodicHook : public TrainHook {
 public:
  enum class AtEnd { kAlways, kIfNew };
  PeriodicHook(int64_t every, AtEnd at_end, std::function<void(const TrainStatus&)> action)
      : every_(every), at_end_(at_end), action_(std::move(action)) {}
  void after_iteration(const TrainStatus& s) override {
    if (crossed(s, every_)) run(s);
  }
  void at_end(const TrainStatus& s) override {
    if (at_end_ == AtEnd::kIfNew && (s.stopped || last_ == s.env_steps)) return;
    run(s);
  }

 private:
  void run(const TrainStatus& s) {
    action_(s);
    last_ = s.env_steps;
  }
  int64_t every_;
  AtEnd at_end_;
  std::function<void(const TrainStatus&)> action_;
  int64_t last_ = -1;
};

// The live progress line: steps, rates, ETA (the earlier of the step count and the time
// budget), train success and the last evaluation.
class ProgressHook : public TrainHook {
 public:
  ProgressHook(int64_t total, int64_t start, double seconds_left,
               std::function<std::string()> last_eval)
      : progress_("train", total, "steps", 2.0), last_eval_(std::move(last_eval)) {
    progress_.set_start(start);
    progress_.set_time_limit(seconds_left);
  }
  void after_iteration(const TrainStatus& s) override {
    char note[160];
    std::snprintf(note, sizeof note, "updates %lld  %.1f upd/s  train success %.2f%s",
                  static_cast<long long>(s.updates),
                  s.sitting_updates / std::max(1e-9, s.sitting_seconds), s.train_success,
                  last_eval_().c_str());
    progress_.update(s.env_steps, note);
  }
  void at_end(const TrainStatus&) override { progress_.finish(); }

 private:
  core::Progress progress_;
  std::function<std::string()> last_eval_;
};

}  // namespace

struct Trainer::State {
  std::shared_ptr<const core::DemoSet> demos;
  std::string run_dir;
  TrainOptions train;
  EvalOptions eval;
  SacOptions sac_options;
  int threads = 1;
  std::unique_ptr<envs::TaskSuite> suite;
  std::vector<const core::Demo*> train_demos;
  ImitatorReward reward{RewardOptions{}};
  std::unique_ptr<ReplayBuffer> replay;
  std::shared_ptr<models::Actor> actor;
  std::shared_ptr<models::CriticEnsemble> critics;  // null without a critic (BC)
  std::unique_ptr<Algorithm> algo;                  // SAC or BC
  std::unique_ptr<DemoPolicy> policy;
  core::Rng rng;  // starts, warm-up actions and batches, in the order the loop draws them
  std::unique_ptr<Collector> collector;
  std::vector<std::shared_ptr<TrainHook>> user_hooks;
  GradientHook gradient_hook;
  int64_t env_steps = 0;
  std::map<std::string, double> stat_sum;
  int64_t stat_count = 0;
  nlohmann::json last_eval;    // the latest evaluation of this sitting
  double elapsed_before = 0;   // seconds of earlier sittings (resume) and finished run() calls
  double sitting_minutes = 0;  // limit_sitting(); 0: none
  bool run_over = false;       // the last run() ended the run (Trainer::finished)
  std::optional<std::chrono::steady_clock::time_point> sitting;  // set while run() is running

  /// Training seconds over all sittings, up to now.
  double elapsed() const {
    return elapsed_before +
           (sitting
                ? std::chrono::duration<double>(std::chrono::steady_clock::now() - *sitting).count()
                : 0.0);
  }
  double train_success() const {
    return collector->finished()
               ? static_cast<double>(collector->successes()) / collector->finished()
               : 0.0;
  }

  void iterate();  // one iteration of Algorithm 2: collect (unless BC), update
  void update();
  nlohmann::json evaluate_now();
  void log_row(const nlohmann::json& eval, const TrainStatus& status);
};

Trainer::Trainer(const nlohmann::json& config, std::shared_ptr<const core::DemoSet> demos,
                 std::string run_dir)
    : s_(std::make_unique<State>()) {
  State& s = *s_;
  s.demos = std::move(demos);
  s.run_dir = std::move(run_dir);
  s.train = config.at("train").get<TrainOptions>();
  s.eval = config.at("eval").get<EvalOptions>();
  s.sac_options = config.at("sac").get<SacOptions>();
  s.threads = config.at("threads").get<int>();
  if (s.train.envs < 1) throw core::Error("", "train.envs", "must be >= 1");
  torch::set_num_threads(s.threads);
  torch::manual_seed(config.at("seed").get<uint64_t>());
  s.rng = core::Rng(config.at("seed").get<uint64_t>()).split(7);
  s.suite = envs::make_suite(s.demos->spec, "demos");
  for (int i : s.demos->indices(core::kSplitTrain))
    s.train_demos.push_back(&s.demos->demos[static_cast<size_t>(i)]);
  if (s.train_demos.empty()) throw core::Error("", "demos", "the demo set has no train split");
  s.reward = ImitatorReward(config.at("reward").get<RewardOptions>());
  s.replay = std::make_unique<ReplayBuffer>(s.train_demos, config.at("replay").get<ReplayOptions>(),
                                            s.reward);

  const auto spec = model_spec(*s.demos);
  const models::ActionBounds bounds = action_bounds(s.suite->spec());
  auto& registry = models::Registry::global();
  const Method& m = method(config.at("method").get<std::string>());
  s.actor = registry.make_actor(arch(config, "actor"), spec, arch_options(config, "actor"));
  if (m.algorithm == "bc") {
    s.algo = std::make_unique<BC>(s.actor, config.at("bc").get<BcOptions>(), bounds);
  } else {
    const std::string c = sac_critic_arch(config, m);
    const nlohmann::json options = arch_options(config, "critic");
    // One statement each: the order of construction draws the initial weights (the critics',
    // then the targets', which then start as copies of the critics).
    s.critics = registry.make_critics(c, spec, options, 2);
    auto targets = registry.make_critics(c, spec, options, 2);
    s.algo =
        std::make_unique<SAC>(s.actor, s.critics, targets, spec.action_dim, s.sac_options, bounds);
  }
  s.policy = std::make_unique<DemoPolicy>(*s.actor, bounds);
  s.collector =
      std::make_unique<Collector>(*s.suite, s.train_demos, s.train.envs, s.threads,
                                  s.train.start_noise, s.reward, *s.replay, *s.policy, s.rng);
  if (!s.collector->starts_on_demo_states())
    std::fprintf(stderr,
                 "itorl: note: %s envs cannot restore demo states; every episode starts at its "
                 "demo's first state (no random starts)\n",
                 s.suite->name().c_str());
}

Trainer::~Trainer() = default;

int64_t Trainer::env_steps() const { return s_->env_steps; }

void Trainer::limit_sitting(double minutes) {
  if (!(minutes > 0)) throw core::Error("", "--minutes", "must be positive");
  s_->sitting_minutes = minutes;
}

bool Trainer::finished() const { return s_->run_over; }

double Trainer::elapsed_seconds() const { return s_->elapsed(); }

void Trainer::add_hook(std::shared_ptr<TrainHook> hook) {
  s_->user_hooks.push_back(std::move(hook));
}

void Trainer::set_gradient_hook(GradientHook hook) { s_->gradient_hook = std::move(hook); }

std::pair<int64_t, int64_t> Trainer::parameter_counts() const {
  return {models::parameter_count(*s_->actor),
          s_->critics ? models::parameter_count(*s_->critics) / s_->critics->size() : 0};
}

void Trainer::State::iterate() {
  if (algo->interacts()) {
    env_steps += collector->collect(env_steps < train.warmup_steps);
    if (env_steps >= train.warmup_steps) update();
  } else {
    // Learning from the demos alone: the step counter follows SAC's schedule (the env steps
    // at which SAC would have made as many updates), so curves share their x-axis.
    env_steps += train.envs;
    update();
  }
}

void Trainer::State::update() {
  for (int u = 0; u < train.updates_per_collect; ++u) {
    const Batch batch = replay->sample(sac_options.batch_size, rng, !algo->interacts());
    for (const auto& [k, v] : algo->compute_gradients(batch)) stat_sum[k] += v;
    if (gradient_hook) gradient_hook(*algo);
    algo->apply_gradients();
    ++stat_count;
  }
  policy->invalidate();
}

nlohmann::json Trainer::State::evaluate_now() {
  const auto results = algos::evaluate(*actor, *suite, *demos, eval, threads);
  const nlohmann::json j = to_json(results, env_steps);
  fs::create_directories(run_dir + "/eval");
  core::write_file_atomic(run_dir + "/eval/" + std::to_string(env_steps) + ".json",
                          j.dump(2) + "\n");
  return j;
}

void Trainer::State::log_row(const nlohmann::json& eval_json, const TrainStatus& t) {
  const double seconds = t.sitting_seconds;
  std::map<std::string, double> row{
      {"env_steps", static_cast<double>(env_steps)},
      {"updates", static_cast<double>(algo->updates())},
      {"episodes", static_cast<double>(collector->finished())},
      {"train_success", train_success()},
      {"env_steps_per_s", seconds > 0 ? t.sitting_env_steps / seconds : 0.0},
      {"updates_per_s", seconds > 0 ? t.sitting_updates / seconds : 0.0},
      {"elapsed_s", elapsed()}};
  for (const auto& key : algo->stat_names())
    row[key] = stat_count ? stat_sum[key] / stat_count : NAN;
  for (const char* split : {"seen", "new_demo", "new_map"})
    row[std::string("success_") + split] =
        eval_json.contains(split) ? eval_json[split]["success"].get<double>() : NAN;
  core::MetricsWriter(run_dir + "/metrics.csv", core::MetricsWriter::Format::kCsv).write(row);
  stat_sum.clear();
  stat_count = 0;
}

void Trainer::checkpoint() {
  State& s = *s_;
  save_archive(s.run_dir + "/checkpoints/latest.pt", [&](torch::serialize::OutputArchive& archive) {
    s.algo->save(archive);
    s.replay->save(archive);
    archive.write("trainer/counters", torch::tensor({s.env_steps, s.collector->finished(),
                                                     s.collector->successes(), s.stat_count},
                                                    torch::kLong));
    std::vector<double> sums;
    for (const auto& key : s.algo->stat_names()) sums.push_back(s.stat_sum[key]);
    archive.write("trainer/stat_sum", torch::tensor(sums, torch::kDouble));
    archive.write("trainer/elapsed", torch::tensor({s.elapsed()}, torch::kDouble));
    archive.write("trainer/rng", rng_tensor(s.rng));
    archive.write("trainer/torch_rng", generator_state());
    s.collector->save(archive);
  });
}

void Trainer::resume() {
  State& s = *s_;
  const std::string path = s.run_dir + "/checkpoints/latest.pt";
  load_archive(path, [&](torch::serialize::InputArchive& archive) {
    s.algo->load(archive);
    s.replay->load(archive);
    torch::Tensor counters, sums, elapsed, rng, torch_rng;
    archive.read("trainer/counters", counters);
    s.env_steps = counters[0].item<int64_t>();
    s.collector->set_counts(counters[1].item<int64_t>(), counters[2].item<int64_t>());
    s.stat_count = counters[3].item<int64_t>();
    archive.read("trainer/stat_sum", sums);
    const std::vector<std::string> names = s.algo->stat_names();
    if (sums.numel() != static_cast<int64_t>(names.size()))
      throw core::Error("", "trainer/stat_sum", "written by another method");
    int64_t k = 0;
    for (const auto& key : names) s.stat_sum[key] = sums[k++].item<double>();
    archive.read("trainer/elapsed", elapsed);
    s.elapsed_before = elapsed[0].item<double>();
    archive.read("trainer/rng", rng);
    archive.read("trainer/torch_rng", torch_rng);
    s.collector->load(archive);
    s.rng = rng_from(rng);
    set_generator_state(torch_rng);
  });
  s.policy->invalidate();
  // Rows logged after the checkpoint (a crash, not a clean stop) would repeat: drop them.
  const std::string metrics = s.run_dir + "/metrics.csv";
  if (fs::exists(metrics)) {
    std::ifstream in(metrics);
    std::string header, line, kept;
    std::getline(in, header);
    kept = header + "\n";
    while (std::getline(in, line))
      if (!line.empty() &&
          std::stod(line.substr(0, line.find(','))) <= static_cast<double>(s.env_steps))
        kept += line + "\n";
    core::write_file_atomic(metrics, kept);
  }
}

nlohmann::json Trainer::run() {
  State& s = *s_;
  const auto t0 = std::chrono::steady_clock::now();
  s.sitting = t0;
  s.last_eval = nlohmann::json();
  const int64_t steps0 = s.env_steps, updates0 = s.algo->updates();
  auto seconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  double seconds_left = -1;  // what this sitting may train: the run's budget and --minutes
  if (s.train.max_minutes > 0) seconds_left = std::max(0.0, 60 * s.train.max_minutes - s.elapsed());
  if (s.sitting_minutes > 0)
    seconds_left =
        seconds_left < 0 ? 60 * s.sitting_minutes : std::min(seconds_left, 60 * s.sitting_minutes);

  // The hooks, in the order they run after each iteration: evaluation (and its metrics row),
  // checkpoint, progress line, then the user's. At the end, in the same order: a final
  // evaluation unless the loop was stopped, the checkpoint, the progress line's last update.
  std::vector<std::shared_ptr<TrainHook>> hooks{
      std::make_shared<PeriodicHook>(s.train.eval_every, PeriodicHook::AtEnd::kIfNew,
                                     [&](const TrainStatus& t) {
                                       s.last_eval = s.evaluate_now();
                                       TrainStatus now = t;  // rates over the sitting so far,
                                       now.sitting_seconds = seconds();  // evaluations included
                                       s.log_row(s.last_eval, now);
                                     }),
      std::make_shared<PeriodicHook>(s.train.checkpoint_every, PeriodicHook::AtEnd::kAlways,
                                     [&](const TrainStatus&) { checkpoint(); }),
      std::make_shared<ProgressHook>(s.train.env_steps, s.env_steps, seconds_left, [&] {
        if (!s.last_eval.contains("seen")) return std::string();
        return "  eval seen " +
               std::to_string(s.last_eval["seen"]["success"].get<double>()).substr(0, 4);
      })};
  hooks.insert(hooks.end(), s.user_hooks.begin(), s.user_hooks.end());
  auto status = [&](int64_t before) {
    TrainStatus t;
    t.env_steps = s.env_steps;
    t.env_steps_before = before;
    t.updates = s.algo->updates();
    t.sitting_env_steps = s.env_steps - steps0;
    t.sitting_updates = s.algo->updates() - updates0;
    t.sitting_seconds = seconds();
    t.train_success = s.train_success();
    return t;
  };

  bool stopped = false;
  s.run_over = false;
  while (s.env_steps < s.train.env_steps) {
    if (stop_requested().load()) {
      stopped = true;
      break;
    }
    if (s.train.max_minutes > 0 && s.elapsed() > 60 * s.train.max_minutes) {
      s.run_over = true;  // the run's time budget
      break;
    }
    if (s.sitting_minutes > 0 && seconds() > 60 * s.sitting_minutes) break;
    const int64_t before = s.env_steps;
    s.iterate();
    const TrainStatus t = status(before);
    for (const auto& hook : hooks) hook->after_iteration(t);
    bool done = false;
    for (const auto& hook : hooks) done = hook->done(t) || done;
    if (done) {
      s.run_over = true;  // a hook ended the run (early stop)
      break;
    }
  }
  if (s.env_steps >= s.train.env_steps) s.run_over = true;
  TrainStatus end = status(s.env_steps);
  end.stopped = stopped;
  for (const auto& hook : hooks) hook->at_end(end);
  s.elapsed_before = s.elapsed();
  s.sitting.reset();
  return s.last_eval;
}

}  // namespace itorl::algos
