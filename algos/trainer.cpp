#include "algos/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <thread>
#include <vector>

#include "algos/bc.h"
#include "algos/collector.h"
#include "algos/methods.h"
#include "algos/policy.h"
#include "algos/policy_file.h"
#include "algos/process_group.h"
#include "algos/trainer_state.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/failpoint.h"
#include "core/json_text.h"
#include "core/metrics.h"
#include "core/progress.h"
#include "core/rng.h"
#include "core/tfevents.h"
#include "envs/registry.h"
#include "models/flop_counter.h"
#include "models/registry.h"

namespace itorl::algos {
namespace fs = std::filesystem;

std::atomic<bool>& stop_requested() {
  static std::atomic<bool> flag{false};
  return flag;
}

namespace {

// Calls `action` when the env steps cross a multiple of `every`, and once at the end: always
// (kAlways), or when the run is over and the action did not already run at that step (kIfNew: a
// sitting that ends between evaluations, stopped or out of minutes, evaluates nothing, so its
// resumed run logs exactly the rows of an uninterrupted one).
class PeriodicHook : public TrainHook {
 public:
  enum class AtEnd { kAlways, kIfNew };
  // `last`: the env steps at which the action last ran before this sitting (-1: never).
  PeriodicHook(int64_t every, AtEnd at_end, std::function<void(const TrainStatus&)> action,
               int64_t last = -1)
      : every_(every), at_end_(at_end), action_(std::move(action)), last_(last) {}
  void after_iteration(const TrainStatus& s) override {
    if (crossed(s, every_)) run(s);
  }
  void at_end(const TrainStatus& s) override {
    if (at_end_ == AtEnd::kIfNew && (!s.run_over || last_ == s.env_steps)) return;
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
  int64_t last_;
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

namespace {

// Rank r's share of `total` over `ranks`: equal parts, the first total % ranks one larger.
int share(int total, int rank, int ranks) { return total / ranks + (rank < total % ranks ? 1 : 0); }

}  // namespace

Trainer::Trainer(const nlohmann::json& config, std::shared_ptr<const core::DemoSet> demos,
                 std::string run_dir, std::shared_ptr<ProcessGroup> group)
    : s_(std::make_unique<State>()) {
  State& s = *s_;
  s.demos = std::move(demos);
  s.run_dir = std::move(run_dir);
  s.train = config.at("train").get<TrainOptions>();
  s.eval = config.at("eval").get<EvalOptions>();
  s.sac_options = config.at("sac").get<SacOptions>();
  s.threads = config.at("threads").get<int>();
  s.group = std::move(group);
  if (s.group) {
    s.rank = s.group->rank();
    s.ranks = s.group->size();
  }
  const int configured = config.value("ranks", 1);
  if (configured != s.ranks)
    throw core::Error("", "ranks",
                      "the config says " + std::to_string(configured) +
                          ", but this process is one of " + std::to_string(s.ranks) + " ranks");
  if (s.train.envs < 1) throw core::Error("", "train.envs", "must be >= 1");
  if (s.train.starts != "demo_states" && s.train.starts != "env")
    throw core::Error("", "train.starts", "'" + s.train.starts + "': expected demo_states or env");
  if (!s.train.keep_best.empty()) {
    const std::string& k = s.train.keep_best;
    if (k != "seen" && k != "new_demo" && k != "new_map")
      throw core::Error("", "train.keep_best",
                        "'" + k + "': expected \"\" (off), seen, new_demo or new_map");
    if (s.demos->indices(k == "seen" ? core::kSplitTrain : k).empty())
      throw core::Error("", "train.keep_best",
                        "the demo set has no " + k + " demos to choose the best policy by");
  }
  if (s.train.envs < s.ranks)
    throw core::Error("", "train.envs",
                      "is " + std::to_string(s.train.envs) + ": each of the " +
                          std::to_string(s.ranks) + " ranks needs at least one env");
  if (s.sac_options.batch_size < s.ranks)
    throw core::Error("", "sac.batch_size", "must be at least the number of ranks");
  s.local_envs = share(s.train.envs, s.rank, s.ranks);
  // The global batch is one process's: K demos × ⌊batch / K⌋ rows. The ranks share out its
  // demos (each demo's rows on one rank: fewer demos per rank, fewer attention products),
  // or, with fewer demos than ranks, every demo's rows.
  const int K = config.at("replay").at("demos_per_batch").get<int>();
  if (s.ranks > 1 && K >= s.ranks) {
    const int rows = std::max(1, s.sac_options.batch_size / K);
    s.local_demos = share(K, s.rank, s.ranks);
    s.local_batch = s.local_demos * rows;
    s.global_batch = K * rows;
  } else {
    s.local_batch = share(s.sac_options.batch_size, s.rank, s.ranks);
    s.global_batch = s.sac_options.batch_size;
  }
  torch::set_num_threads(s.threads);
  const auto seed = config.at("seed").get<uint64_t>();
  torch::manual_seed(seed);
  // Rank 0 draws as a single process does; the others from streams of their own.
  s.rng = core::Rng(seed).split(7);
  if (s.rank > 0) s.rng = s.rng.split(1000 + static_cast<uint64_t>(s.rank));
  s.suite = envs::make_suite(s.demos->spec, "demos");
  for (int i : s.demos->indices(core::kSplitTrain))
    s.train_demos.push_back(&s.demos->demos[static_cast<size_t>(i)]);
  if (s.train_demos.empty()) throw core::Error("", "demos", "the demo set has no train split");
  s.reward =
      ImitatorReward(config.at("reward").get<RewardOptions>(), s.suite->spec(), s.train_demos);
  const bool privileged = privileged_critic(config);
  s.replay = std::make_unique<ReplayBuffer>(s.train_demos, config.at("replay").get<ReplayOptions>(),
                                            s.reward, privileged);

  s.spec = model_spec(*s.demos, config);
  const models::ModelSpec& spec = s.spec;
  const models::ActionBounds bounds = policy_bounds(s.suite->spec(), config);
  auto& registry = models::Registry::global();
  const Method& m = method(config.at("method").get<std::string>());
  if (m.algorithm == "none")
    throw core::Error("", "method",
                      "'" + m.name + "' learns nothing: `itorl train` only evaluates it");
  s.algorithm = m.algorithm;
  s.config_text = config.dump(2);
  s.config = config;
  s.actor = registry.make_actor(arch(config, "actor"), spec, arch_options(config, "actor"));
  if (m.algorithm == "bc") {
    s.algo = std::make_unique<BC>(s.actor, config.at("bc").get<BcOptions>(), bounds);
  } else {
    const std::string c = sac_critic_arch(config, m);
    const nlohmann::json options = arch_options(config, "critic");
    // One statement each: the order of construction draws the initial weights (the critics',
    // then the targets', which then start as copies of the critics).
    const models::ModelSpec cspec = critic_spec(*s.demos, config);  // S + F when privileged
    s.critics = registry.make_critics(c, cspec, options, 2);
    auto targets = registry.make_critics(c, cspec, options, 2);
    s.algo = std::make_unique<SAC>(s.actor, s.critics, targets, spec.action_dim, s.sac_options,
                                   bounds, privileged);
  }
  if (s.group) {
    // Each rank made its demos and networks at its own speed.
    s.group->wait_for_peers("make their demos and networks");
    // One set of networks: rank 0's (the same seed built the same ones; this makes it so).
    s.group->broadcast(s.algo->state_buffers());
    // Policy noise and dropout differ by rank from here on.
    if (s.rank > 0) torch::manual_seed(seed * 1000003 + static_cast<uint64_t>(s.rank));
  }
  s.policy = std::make_unique<DemoPolicy>(*s.actor, bounds);
  CollectorOptions collection;
  collection.envs = s.local_envs;
  collection.threads = s.threads;
  collection.start_noise = s.train.start_noise;
  collection.env_starts = s.train.starts == "env";
  collection.timeout_terminal = s.train.timeout_terminal;
  collection.failure_weighted = s.train.failure_weighted;
  collection.failure_window = s.train.failure_window;
  s.collector = std::make_unique<Collector>(*s.suite, s.train_demos, collection, s.reward,
                                            *s.replay, *s.policy, s.rng);
  if (s.lead() && !s.collector->starts_on_demo_states())
    std::fprintf(stderr,
                 "itorl: note: %s envs cannot restore demo states; every episode starts at its "
                 "demo's first state (no random starts)\n",
                 s.suite->name().c_str());
}

Trainer::~Trainer() = default;

int64_t Trainer::env_steps() const { return s_->env_steps; }

int Trainer::rank() const { return s_->rank; }

int Trainer::ranks() const { return s_->ranks; }

void Trainer::limit_sitting(double minutes) {
  if (!(minutes > 0)) throw core::Error("", "--minutes", "must be positive");
  s_->sitting_minutes = minutes;
}

bool Trainer::finished() const { return s_->run_over; }

bool Trainer::finished_already(bool finished_file) {
  State& s = *s_;
  const bool at_end = s.env_steps >= s.train.env_steps ||
                      (s.train.max_minutes > 0 && s.elapsed() >= 60 * s.train.max_minutes);
  // Rank 0 decides for all (the ranks may not share a file system, and each keeps its own
  // training time): the others follow its word.
  bool finished = s.lead() && finished_file && at_end;
  if (s.group) {
    const torch::Tensor t = torch::tensor({finished ? 1.0 : 0.0}, torch::kFloat64);
    s.group->all_reduce_sum(t);
    finished = t.item<double>() > 0;
  }
  return finished;
}

double Trainer::elapsed_seconds() const { return s_->elapsed(); }

void Trainer::add_hook(std::shared_ptr<TrainHook> hook) {
  if (!hook) throw core::Error("", "hooks", "a null hook");
  hook->attach(*this);
  s_->user_hooks.push_back(std::move(hook));
}

const std::vector<std::string>& Trainer::builtin_hook_names() {
  static const std::vector<std::string> names{kEvaluationHook, kCheckpointHook, kProgressHook};
  return names;
}

void Trainer::check_builtin_hook(const std::string& name) {
  const auto& names = builtin_hook_names();
  if (std::find(names.begin(), names.end(), name) == names.end())
    throw core::Error("", "hooks",
                      "no built-in hook '" + name + "' to replace: the trainer's are " +
                          kEvaluationHook + ", " + kCheckpointHook + " and " + kProgressHook);
}

void Trainer::replace_hook(const std::string& name, std::shared_ptr<TrainHook> hook) {
  check_builtin_hook(name);
  if (hook) hook->attach(*this);
  s_->replaced[name] = std::move(hook);
}

models::Actor& Trainer::actor() { return *s_->actor; }

const core::DemoSet& Trainer::demos() const { return *s_->demos; }

const std::string& Trainer::run_dir() const { return s_->run_dir; }

nlohmann::json Trainer::evaluate() { return s_->evaluate_now(); }

void Trainer::set_gradient_hook(GradientHook hook) { s_->gradient_hook = std::move(hook); }

void Trainer::on_evaluation(EvaluationHook hook) { s_->evaluation_hook = std::move(hook); }

std::pair<int64_t, int64_t> Trainer::parameter_counts() const {
  return {models::parameter_count(*s_->actor),
          s_->critics ? models::parameter_count(*s_->critics) / s_->critics->size() : 0};
}

void Trainer::State::iterate() {
  checkpoint_current = false;
  if (algo->interacts()) {
    const int n = collector->collect(env_steps < train.warmup_steps);
    env_steps += ranks > 1 ? train.envs : n;  // every rank's envs took a step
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
    const Batch batch = replay->sample(local_batch, rng, !algo->interacts(), local_demos);
    const auto t0 = std::chrono::steady_clock::now();
    // The sitting's summary reports an update's work: the third one's (past the first
    // allocations), counted operator by operator (which slows that one update down).
    std::optional<models::FlopCounter> counter;
    if (++sitting_updates == 3) counter.emplace();
    const std::map<std::string, double> stats = algo->compute_gradients(batch);
    // A rank that dies between its gradients and their sum (the others are in the sum).
    if (core::failpoint("trainer.kill_mid_update")) std::raise(SIGKILL);
    if (group) reduce_gradients();
    if (gradient_hook) gradient_hook(*algo);
    check_finite(stats, batch, false);  // nothing non-finite reaches the parameters
    algo->apply_gradients();
    if (counter) {
      update_work = counter->count();
      counter.reset();
    } else {
      update_seconds +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    check_finite(stats, batch, true);
    for (const auto& [k, v] : stats) stat_sum[k] += v;
    ++stat_count;
  }
  policy->invalidate();
}

nlohmann::json Trainer::run() {
  State& s = *s_;
  s.open_streams();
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
  // evaluation when the run is over, the checkpoint, the progress line's last update.
  std::vector<std::pair<std::string, std::shared_ptr<TrainHook>>> builtin{
      {kEvaluationHook,
       std::make_shared<PeriodicHook>(
           s.train.eval_every, PeriodicHook::AtEnd::kIfNew,
           [&](const TrainStatus& t) {
             s.last_eval = s.evaluate_and_record();
             s.evaluated_at = s.env_steps;
             s.checkpoint_current = false;     // the row took the sums, best/ may have moved
             TrainStatus now = t;              // rates over the sitting so far,
             now.sitting_seconds = seconds();  // evaluations included
             s.log_row(s.last_eval, now);
             s.keep_best(s.last_eval);
             if (s.lead() && s.evaluation_hook)
               s.evaluation_hook({s.env_steps, s.last_eval, *s.actor, s.events.get()});
             // A crash between an evaluation and the next checkpoint.
             if (core::failpoint("trainer.kill_after_evaluation")) std::raise(SIGKILL);
           },
           s.evaluated_at)},
      {kCheckpointHook,
       // At the end only if anything changed since the newest checkpoint: the final one is
       // written once, and a resumed sitting that trains nothing writes none.
       std::make_shared<PeriodicHook>(s.train.checkpoint_every, PeriodicHook::AtEnd::kAlways,
                                      [&](const TrainStatus&) {
                                        if (!s.checkpoint_current) checkpoint();
                                      })}};
  if (s.lead())  // one progress line for all ranks
    builtin.emplace_back(
        kProgressHook,
        std::make_shared<ProgressHook>(s.train.env_steps, s.env_steps, seconds_left, [&] {
          if (!s.last_eval.contains("seen")) return std::string();
          return "  eval seen " +
                 std::to_string(s.last_eval["seen"]["success"].get<double>()).substr(0, 4);
        }));
  std::vector<std::shared_ptr<TrainHook>> hooks;
  for (auto& [name, hook] : builtin) {
    const auto replaced = s.replaced.find(name);
    if (replaced == s.replaced.end())
      hooks.push_back(hook);
    else if (replaced->second)  // null: dropped
      hooks.push_back(replaced->second);
  }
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
    // 1: a stop request, 2: the run's time budget, 3: the sitting's limit, 0: go on.
    int decision = stop_requested().load()                                             ? 1
                   : s.train.max_minutes > 0 && s.elapsed() > 60 * s.train.max_minutes ? 2
                   : s.sitting_minutes > 0 && seconds() > 60 * s.sitting_minutes       ? 3
                                                                                       : 0;
    if (s.group) decision = s.agree(decision);
    if (decision == 1) {
      stopped = true;
      break;
    }
    if (decision == 2) {
      s.run_over = true;  // the run's time budget
      break;
    }
    if (decision == 3) break;
    const int64_t before = s.env_steps;
    if (core::failpoint("trainer.hang")) {  // a rank that hangs and ignores the stop signal
      std::signal(SIGTERM, SIG_IGN);
      std::fprintf(stderr, "itorl: failpoint trainer.hang: rank %d hangs, ignoring SIGTERM\n",
                   s.rank);
      for (;;) std::this_thread::sleep_for(std::chrono::hours(1));
    }
    s.iterate();
    const TrainStatus t = status(before);
    for (const auto& hook : hooks) hook->after_iteration(t);
    // A hook of the user's may change what a checkpoint holds (it has the Trainer): the end's
    // checkpoint is not skipped after one ran.
    if (!s.user_hooks.empty() || !s.replaced.empty()) s.checkpoint_current = false;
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
  end.run_over = s.run_over;
  for (const auto& hook : hooks) hook->at_end(end);
  // Over at a step evaluated before this sitting (killed between its final checkpoint and
  // final.json): the run's last evaluation is that one, as rank 0 recorded it.
  if (s.run_over && s.last_eval.empty() && s.lead() && s.evaluated_at == s.env_steps &&
      fs::exists(eval_file(s.run_dir, s.env_steps)))
    s.last_eval = core::read_json_file(eval_file(s.run_dir, s.env_steps));
  if (s.group && s.lead() && s.reduces > 0)
    std::printf(
        "ranks: the gradients' all-reduce took %.2f ms per update, %.1f %% of this "
        "sitting (%lld floats, %.1f MB)\n",
        1000 * s.reduce_seconds / s.reduces, 100 * s.reduce_seconds / seconds(),
        static_cast<long long>(s.algo->gradient_buffer().numel()),
        4e-6 * static_cast<double>(s.algo->gradient_buffer().numel()));
  if (s.lead() && s.update_work && s.sitting_updates > 3 && s.update_seconds > 0) {
    // The timed updates exclude the counted one: the rate is the updates' own.
    const double rate =
        s.update_work->total() * static_cast<double>(s.sitting_updates - 1) / s.update_seconds;
    // Measured once per process and thread count (a quarter of a second), after training.
    static std::map<int, double> peaks;
    double& peak = peaks[torch::get_num_threads()];
    if (peak == 0) peak = models::sgemm_peak_gflops() * 1e9;
    std::printf(
        "compute: %s per update; the updates took %.0f %% of this sitting at %.2f GFLOP/s per "
        "rank, %.0f %% of this machine's sgemm peak (%.1f GFLOP/s on %d thread(s), measured "
        "after training)\n",
        s.update_work->describe().c_str(), 100 * s.update_seconds / seconds(), rate / 1e9,
        100 * rate / peak, peak / 1e9, torch::get_num_threads());
  }
  s.update_seconds = 0;
  s.sitting_updates = 0;
  s.update_work.reset();
  s.reduce_seconds = 0;
  s.reduces = 0;
  s.elapsed_before = s.elapsed();
  s.sitting.reset();
  return s.last_eval;
}

}  // namespace itorl::algos
