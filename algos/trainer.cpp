#include "algos/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <thread>
#include <vector>

#include "algos/bc.h"
#include "algos/collector.h"
#include "algos/methods.h"
#include "algos/policy.h"
#include "algos/policy_file.h"
#include "algos/process_group.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/failpoint.h"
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
// (kAlways), or when the run is over and the action did not just run at that step (kIfNew: a
// sitting that ends between evaluations, stopped or out of minutes, evaluates nothing, so its
// resumed run logs exactly the rows of an uninterrupted one).
class PeriodicHook : public TrainHook {
 public:
  enum class AtEnd { kAlways, kIfNew };
  PeriodicHook(int64_t every, AtEnd at_end, std::function<void(const TrainStatus&)> action)
      : every_(every), at_end_(at_end), action_(std::move(action)) {}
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
  // replace_hook(): built-in hooks by name, replaced by these (null: dropped).
  std::map<std::string, std::shared_ptr<TrainHook>> replaced;
  GradientHook gradient_hook;
  std::shared_ptr<ProcessGroup> group;  // null: one process
  int rank = 0, ranks = 1;
  int local_envs = 0, local_batch = 0;  // this rank's shares of train.envs and sac.batch_size
  int local_demos = 0;        // ranks: this rank's share of the batch's demos (0: the replay's own)
  int global_batch = 0;       // the batch all ranks sample together
  int64_t generation = 0;     // checkpoint sets written by ranks (ranks > 1)
  double reduce_seconds = 0;  // this sitting's time in the gradients' all-reduce
  int64_t reduces = 0;
  double update_seconds = 0;  // this sitting's time in updates (gradients, all-reduce, steps)
  int64_t sitting_updates = 0;
  std::optional<models::FlopCount> update_work;  // one update of this sitting, counted
  int64_t env_steps = 0;
  int64_t last_checkpoint = -1;  // env steps of the newest checkpoint on disk (-1: none)
  std::map<std::string, double> stat_sum;
  int64_t stat_count = 0;
  nlohmann::json last_eval;    // the latest evaluation of this sitting
  double elapsed_before = 0;   // seconds of earlier sittings (resume) and finished run() calls
  double sitting_minutes = 0;  // limit_sitting(); 0: none
  bool run_over = false;       // the last run() ended the run (Trainer::finished)
  std::optional<std::chrono::steady_clock::time_point> sitting;  // set while run() is running
  std::string algorithm;      // "sac" or "bc": the prefix of its statistics' TensorBoard tags
  std::string config_text;    // the resolved config, the event stream's first text
  bool resumed = false;       // resume() ran: the streams continue rather than start over
  bool streams_open = false;  // metrics.csv and the event stream are set up (the first run())
  std::unique_ptr<core::EventWriter> events;  // rank 0 with train.tensorboard; else null
  EvaluationHook evaluation_hook;
  nlohmann::json config;  // the resolved config (written into best/policy.json)
  models::ModelSpec spec;
  // train.keep_best: the evaluation best/ holds (success -1: none yet).
  double best_success = -1, best_return = 0;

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

  bool lead() const { return rank == 0; }
  void iterate();  // one iteration of Algorithm 2: collect (unless BC), update
  void update();
  /// Stops training with an Error (and nonfinite.json, rank 0) if a statistic or a gradient
  /// (before the step) or a parameter (`after_step`) is not finite.
  void check_finite(const std::map<std::string, double>& stats, const Batch& batch,
                    bool after_step);
  void reduce_gradients();  // ranks: the global batch's mean gradient on every rank
  /// Ranks: one decision for all from each rank's `local` one (the run() loop's codes): any
  /// rank's stop request stops every rank; rank 0's clock decides the time limits.
  int agree(int local) {
    const torch::Tensor t = torch::zeros({2}, torch::kFloat64);
    auto a = t.accessor<double, 1>();
    a[0] = local == 1 ? 1 : 0;
    a[1] = lead() && local > 1 ? local : 0;
    group->all_reduce_sum(t);
    return a[0] > 0 ? 1 : static_cast<int>(a[1]);
  }
  /// The evaluation of the actor as it is now (every rank's episodes gathered with ranks).
  nlohmann::json evaluate_now();
  /// evaluate_now(), written to eval/<env_steps>.json by rank 0.
  nlohmann::json evaluate_and_record();
  void log_row(const nlohmann::json& eval, const TrainStatus& status);
  /// Rank 0, once: a new run starts metrics.csv, the event stream and best/ afresh (what a run
  /// that stopped before its first checkpoint left is of no use); a resumed one continues them.
  void open_streams();
  /// Rank 0, train.keep_best: best/ becomes the actor if `evaluation` beats the best so far. The
  /// new folder is written whole beside it (best.new), then renamed in: a crash leaves one whole
  /// folder (best, or best.old, restored by open_streams).
  void keep_best(const nlohmann::json& evaluation);
};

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

std::string tensorboard_tag(const std::string& column, const std::string& algorithm) {
  const auto ends_with = [&](const std::string& tail) {
    return column.size() > tail.size() &&
           column.compare(column.size() - tail.size(), tail.size(), tail) == 0;
  };
  if (column.rfind("success_", 0) == 0) return "eval/" + column.substr(8);
  if (ends_with("_loss")) return "loss/" + column.substr(0, column.size() - 5);
  if (column == "env_steps_per_s" || column == "updates_per_s") return "speed/" + column;
  if (column == "train_success") return "train/success";
  if (column == "updates" || column == "episodes" || column == "elapsed_s")
    return "train/" + column;
  return algorithm + "/" + column;
}

std::pair<int64_t, int64_t> Trainer::parameter_counts() const {
  return {models::parameter_count(*s_->actor),
          s_->critics ? models::parameter_count(*s_->critics) / s_->critics->size() : 0};
}

void Trainer::State::iterate() {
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

namespace {

// min, max, mean and the count of non-finite entries of a batch tensor, for nonfinite.json.
nlohmann::json tensor_summary(const torch::Tensor& t) {
  if (!t.defined() || t.numel() == 0) return nullptr;
  const torch::Tensor x = t.to(torch::kFloat64);
  const torch::Tensor finite = torch::isfinite(x);
  const torch::Tensor values = x.masked_select(finite);
  nlohmann::json j = {{"shape", t.sizes().vec()}, {"nonfinite", (~finite).sum().item<int64_t>()}};
  if (values.numel() > 0) {
    j["min"] = values.min().item<double>();
    j["max"] = values.max().item<double>();
    j["mean"] = values.mean().item<double>();
  }
  return j;
}

// True if every entry of `t` is finite: one reduction (a sum is finite only if every term is,
// short of an overflow no healthy network comes near).
bool all_finite(const torch::Tensor& t) {
  return !t.defined() || t.numel() == 0 || std::isfinite(t.sum().item<double>());
}

}  // namespace

void Trainer::State::check_finite(const std::map<std::string, double>& stats, const Batch& batch,
                                  bool after_step) {
  torch::NoGradGuard no_grad;
  std::string what;
  const std::vector<Algorithm::Section> sections = algo->sections();
  if (!after_step) {
    for (const auto& [key, value] : stats)
      if (!std::isfinite(value)) {
        what = "the loss statistic " + key + " is " + (std::isnan(value) ? "NaN" : "infinite");
        break;
      }
    // One reduction over the whole gradient buffer; the sections only to name the culprit.
    const torch::Tensor grads = algo->gradient_buffer();
    if (what.empty() && !(grads.defined() && all_finite(grads)))
      for (const auto& sec : sections)
        if (!all_finite(sec.grads)) {
          what = "a gradient of the " + sec.name + " is not finite";
          break;
        }
    if (what.empty() && grads.defined() && !all_finite(grads)) what = "a gradient is not finite";
  } else {
    for (const auto& sec : sections)
      if (!all_finite(sec.values)) {
        what = "a parameter of the " + sec.name + " is not finite after the optimiser's step";
        break;
      }
  }
  if (what.empty()) return;
  const int64_t update = algo->updates() + (after_step ? 0 : 1);
  const std::string diagnostic = run_dir + "/nonfinite.json";
  if (lead()) {
    nlohmann::json j = {{"update", update},
                        {"env_steps", env_steps},
                        {"what", what},
                        {"last_checkpoint_env_steps", last_checkpoint},
                        {"batch",
                         {{"observations", tensor_summary(batch.observations)},
                          {"actions", tensor_summary(batch.actions)},
                          {"rewards", tensor_summary(batch.rewards)},
                          {"next_observations", tensor_summary(batch.next_observations)},
                          {"terminated", tensor_summary(batch.terminated)}}}};
    nlohmann::json st = nlohmann::json::object();
    for (const auto& [key, value] : stats)
      st[key] =
          std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(std::to_string(value));
    j["statistics"] = st;
    core::write_file_atomic(diagnostic, j.dump(2) + "\n");
  }
  throw core::Error(
      diagnostic, "train",
      "update " + std::to_string(update) + " (env step " + std::to_string(env_steps) +
          "): " + what + "; training stopped, the last checkpoint " +
          (last_checkpoint >= 0 ? "(env step " + std::to_string(last_checkpoint) + ") is kept"
                                : "(none yet)") +
          ", the batch's statistics are in this file");
}

void Trainer::State::reduce_gradients() {
  torch::NoGradGuard no_grad;
  // Each rank's loss is a mean over its share: weighted by the share, the sum over ranks is
  // the mean over the global batch (exact for unequal shares too).
  const double weight = static_cast<double>(local_batch) / global_batch;
  const auto t0 = std::chrono::steady_clock::now();
  struct Timer {  // the all-reduce's time, for the sitting's report
    State& s;
    std::chrono::steady_clock::time_point t0;
    ~Timer() {
      s.reduce_seconds +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      ++s.reduces;
    }
  } timer{*this, t0};
  torch::Tensor g = algo->gradient_buffer();
  if (g.defined()) {
    g.mul_(weight);
    group->all_reduce_sum(g);
    return;
  }
  // An algorithm without a gradient buffer: one bucket packed and unpacked here.
  const std::vector<torch::Tensor> params = algo->parameters();
  std::vector<torch::Tensor> parts;
  for (const auto& p : params)
    parts.push_back(p.grad().defined() ? p.grad().reshape({-1}) : torch::zeros({p.numel()}));
  const torch::Tensor bucket = torch::cat(parts).mul_(weight);
  group->all_reduce_sum(bucket);
  int64_t offset = 0;
  for (const auto& p : params) {
    if (p.grad().defined()) p.grad().copy_(bucket.narrow(0, offset, p.numel()).view_as(p));
    offset += p.numel();
  }
}

nlohmann::json Trainer::State::evaluate_now() {
  std::map<std::string, SplitResult> results;
  if (!group) {
    results = algos::evaluate(*actor, policy_bounds(suite->spec(), config), *suite, *demos, eval,
                              threads);
  } else {
    // This rank's episodes, then every rank's sums: every rank holds the whole evaluation.
    auto sums = algos::evaluate_sums(*actor, policy_bounds(suite->spec(), config), *suite, *demos,
                                     eval, threads, "", {rank, ranks});
    std::vector<double> packed;
    for (const auto& [split, r] : sums)
      packed.insert(packed.end(),
                    {r.success, r.ret, r.length, static_cast<double>(r.episodes),
                     static_cast<double>(r.skipped_starts), static_cast<double>(r.dead),
                     static_cast<double>(r.time_limit), static_cast<double>(r.attention_steps),
                     static_cast<double>(r.attention_at_observation),
                     static_cast<double>(r.attention_at_features)});
    const torch::Tensor t = torch::tensor(packed, torch::kFloat64);
    group->all_reduce_sum(t);
    int64_t k = 0;
    for (auto& [split, r] : sums) {
      r.success = t[k++].item<double>();
      r.ret = t[k++].item<double>();
      r.length = t[k++].item<double>();
      r.episodes = static_cast<int>(t[k++].item<double>());
      r.skipped_starts = static_cast<int>(t[k++].item<double>());
      r.dead = static_cast<int>(t[k++].item<double>());
      r.time_limit = static_cast<int>(t[k++].item<double>());
      r.attention_steps = static_cast<int64_t>(t[k++].item<double>());
      r.attention_at_observation = static_cast<int64_t>(t[k++].item<double>());
      r.attention_at_features = static_cast<int64_t>(t[k++].item<double>());
    }
    results = means_of(sums);
  }
  return to_json(results, env_steps);
}

nlohmann::json Trainer::State::evaluate_and_record() {
  const nlohmann::json j = evaluate_now();
  if (!lead()) return j;
  fs::create_directories(run_dir + "/eval");
  core::write_file_atomic(run_dir + "/eval/" + std::to_string(env_steps) + ".json",
                          j.dump(2) + "\n");
  return j;
}

void Trainer::State::log_row(const nlohmann::json& eval_json, const TrainStatus& t) {
  const Collector::RewardTally tally = collector->take_reward_tally();
  if (!lead()) {
    stat_sum.clear();
    stat_count = 0;
    return;
  }
  const double seconds = t.sitting_seconds;
  std::map<std::string, double> row{
      {"env_steps", static_cast<double>(env_steps)},
      {"updates", static_cast<double>(algo->updates())},
      {"episodes", static_cast<double>(collector->finished())},
      // No finished training episode (BC has none): no rate, not 0.
      {"train_success", collector->finished() ? train_success() : NAN},
      {"env_steps_per_s", seconds > 0 ? t.sitting_env_steps / seconds : 0.0},
      {"updates_per_s", seconds > 0 ? t.sitting_updates / seconds : 0.0},
      {"elapsed_s", elapsed()}};
  for (const auto& key : algo->stat_names())
    row[key] = stat_count ? stat_sum[key] / stat_count : NAN;
  // R_Itor's terms over this rank's steps since the last row (NaN without R_Itor's distance).
  const double steps = static_cast<double>(tally.steps);
  row["itor_state"] = tally.steps ? tally.state / steps : NAN;
  row["itor_action"] = tally.steps ? tally.action / steps : NAN;
  row["itor_clipped"] = tally.steps ? static_cast<double>(tally.clipped) / steps : NAN;
  for (const char* split : {"seen", "new_demo", "new_map"})
    row[std::string("success_") + split] =
        eval_json.contains(split) ? eval_json[split]["success"].get<double>() : NAN;
  core::MetricsWriter(run_dir + "/metrics.csv", core::MetricsWriter::Format::kCsv).write(row);
  if (events) {  // the same row, one event, and the evaluation's mean returns
    std::vector<std::pair<std::string, double>> values;
    for (const auto& [key, value] : row)
      if (key != "env_steps") values.emplace_back(tensorboard_tag(key, algorithm), value);
    for (const char* split : {"seen", "new_demo", "new_map"})
      if (eval_json.contains(split))
        values.emplace_back(std::string("eval_return/") + split,
                            eval_json[split]["return"].get<double>());
    events->scalars(env_steps, values);
  }
  stat_sum.clear();
  stat_count = 0;
}

namespace {

// Removes `folder` so that a crash part-way leaves nothing that looks whole: renamed aside first
// (to <folder>.del, which open_streams clears).
void remove_folder(const std::string& folder) {
  if (!fs::exists(folder)) return;
  const std::string aside = folder + ".del";
  fs::remove_all(aside);
  fs::rename(folder, aside);
  fs::remove_all(aside);
}

}  // namespace

void Trainer::State::keep_best(const nlohmann::json& evaluation) {
  const std::string& split = train.keep_best;
  if (!lead() || split.empty() || !evaluation.contains(split)) return;
  const double success = evaluation[split]["success"].get<double>();
  const double ret = evaluation[split]["return"].get<double>();
  if (success < best_success || (success == best_success && ret <= best_return)) return;
  best_success = success;
  best_return = ret;
  nlohmann::json chosen = evaluation[split];
  chosen["split"] = split;
  const std::string best = run_dir + "/best";
  fs::remove_all(best + ".new");
  fs::remove_all(best + ".old");
  write_policy(*actor, config, spec, env_steps, fs::absolute(run_dir).lexically_normal().string(),
               best + ".new", {{"best", chosen}});
  if (fs::exists(best)) fs::rename(best, best + ".old");
  fs::rename(best + ".new", best);
  fs::remove_all(best + ".old");
  std::printf("best: %s success %.3f (return %.2f) at %lld env steps: %s\n", split.c_str(), success,
              ret, static_cast<long long>(env_steps), best.c_str());
  std::fflush(stdout);
}

void Trainer::State::open_streams() {
  if (streams_open || !lead()) return;
  streams_open = true;
  const std::string metrics = run_dir + "/metrics.csv";
  if (!resumed && fs::exists(metrics)) fs::remove(metrics);
  // best/: what a crash while replacing it left (see keep_best), then kept or started afresh.
  const std::string best = run_dir + "/best";
  if (!fs::exists(best) && fs::exists(best + ".old")) fs::rename(best + ".old", best);
  fs::remove_all(best + ".new");
  fs::remove_all(best + ".old");
  fs::remove_all(best + ".del");
  if (!resumed) remove_folder(best);
  if (!train.keep_best.empty() && fs::exists(best + "/policy.json")) {
    const std::string file = best + "/policy.json";
    std::string split;
    int64_t at = 0;
    double success = 0, ret = 0;
    try {
      const nlohmann::json section = nlohmann::json::parse(core::read_file(file)).at("policy");
      at = section.at("env_steps").get<int64_t>();
      const nlohmann::json& kept = section.at("best");
      split = kept.at("split").get<std::string>();
      success = kept.at("success").get<double>();
      ret = kept.at("return").get<double>();
    } catch (const nlohmann::json::exception& e) {
      throw core::Error(file, "policy.best",
                        std::string("unreadable (") + e.what() +
                            "): remove the folder to start the best policy afresh");
    }
    if (split != train.keep_best) {
      std::printf("best: %s was chosen by %s, this run chooses by %s: started afresh\n",
                  best.c_str(), split.c_str(), train.keep_best.c_str());
      remove_folder(best);
    } else if (at > env_steps) {
      // Taken after the checkpoint this run resumed from: its evaluation row is gone too.
      std::printf("best: %s is from %lld env steps, after the checkpoint (%lld): started afresh\n",
                  best.c_str(), static_cast<long long>(at), static_cast<long long>(env_steps));
      remove_folder(best);
    } else {
      best_success = success;
      best_return = ret;
    }
  }
  if (!train.tensorboard) return;
  events = std::make_unique<core::EventWriter>(run_dir + "/tb", resumed ? env_steps : -1);
  if (!events->damage().empty())
    std::fprintf(stderr, "itorl: note: %s: %s; the stream goes on from the record before it\n",
                 events->path().c_str(), events->damage().c_str());
  else if (events->dropped() > 0)
    std::printf("tensorboard: %s: %d record(s) written after the checkpoint dropped\n",
                events->path().c_str(), events->dropped());
  if (!events->continued()) {
    // Markdown: indented four spaces, the config shows as code.
    std::string text;
    size_t at = 0;
    while (at < config_text.size()) {
      const size_t nl = config_text.find('\n', at);
      const size_t end = nl == std::string::npos ? config_text.size() : nl;
      text += "    " + config_text.substr(at, end - at) + "\n";
      at = end + 1;
    }
    events->text("config", env_steps, text);
  }
}

namespace {

std::string rank_file(const std::string& run_dir, int rank, int64_t generation) {
  return run_dir + "/checkpoints/rank" + std::to_string(rank) + "-" + std::to_string(generation) +
         ".pt";
}

}  // namespace

void Trainer::checkpoint() {
  State& s = *s_;
  auto write = [&](torch::serialize::OutputArchive& archive) {
    s.algo->save(archive);
    s.replay->save(archive);
    archive.write("trainer/counters", torch::tensor({s.env_steps, s.collector->finished(),
                                                     s.collector->successes(), s.stat_count},
                                                    torch::kLong));
    std::vector<double> sums;
    for (const auto& key : s.algo->stat_names()) sums.push_back(s.stat_sum[key]);
    archive.write("trainer/stat_sum", torch::tensor(sums, torch::kDouble));
    const Collector::RewardTally& tally = s.collector->reward_tally();
    archive.write("trainer/reward_tally",
                  torch::tensor({tally.state, tally.action, static_cast<double>(tally.clipped),
                                 static_cast<double>(tally.steps)},
                                torch::kDouble));
    archive.write("trainer/elapsed", torch::tensor({s.elapsed()}, torch::kDouble));
    archive.write("trainer/rng", rng_tensor(s.rng));
    archive.write("trainer/torch_rng", generator_state());
    archive.write("trainer/ranks", torch::tensor({int64_t{s.ranks}, s.generation}, torch::kLong));
    s.collector->save(archive);
  };
  const std::string latest = s.run_dir + "/checkpoints/latest.pt";
  if (s.ranks == 1) {
    save_archive(latest, write);
    s.last_checkpoint = s.env_steps;
    return;
  }
  // A set: the other ranks' files of the next generation, then rank 0's latest.pt naming it
  // (the commit: a crash before it leaves the previous set whole), then the old files go.
  ++s.generation;
  if (!s.lead()) save_archive(rank_file(s.run_dir, s.rank, s.generation), write);
  s.group->barrier();
  if (s.lead()) save_archive(latest, write);
  s.group->barrier();
  s.last_checkpoint = s.env_steps;
  if (!s.lead()) {
    const std::string prefix = "rank" + std::to_string(s.rank) + "-";
    const std::string keep = fs::path(rank_file(s.run_dir, s.rank, s.generation)).filename();
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(s.run_dir + "/checkpoints", ec)) {
      const std::string name = e.path().filename();
      if (name.rfind(prefix, 0) == 0 && name != keep && e.path().extension() == ".pt")
        fs::remove(e.path(), ec);
    }
  }
}

void Trainer::resume() {
  State& s = *s_;
  const std::string latest = s.run_dir + "/checkpoints/latest.pt";
  // Rank 0's latest.pt names the set: its ranks and generation, sent to every rank.
  int64_t written_by = 1, generation = 0;
  if (s.lead()) {
    load_archive(latest, [&](torch::serialize::InputArchive& archive) {
      torch::Tensor t;
      if (archive.try_read("trainer/ranks", t)) {
        written_by = t[0].item<int64_t>();
        generation = t[1].item<int64_t>();
      }
    });
  }
  if (s.group) {
    const torch::Tensor set = torch::tensor(
        {static_cast<double>(written_by), static_cast<double>(generation)}, torch::kFloat64);
    s.group->broadcast(set);
    written_by = static_cast<int64_t>(set[0].item<double>());
    generation = static_cast<int64_t>(set[1].item<double>());
  }
  if (written_by != s.ranks)
    throw core::Error(latest, "ranks",
                      "this checkpoint was written by " + std::to_string(written_by) +
                          " rank(s); resume it with --ranks " + std::to_string(written_by) +
                          " (this run has " + std::to_string(s.ranks) + ")");
  s.generation = generation;
  const std::string path = s.lead() ? latest : rank_file(s.run_dir, s.rank, generation);
  load_archive(path, [&](torch::serialize::InputArchive& archive) {
    s.algo->load(archive);
    s.replay->load(archive);
    torch::Tensor counters, sums, elapsed, rng, torch_rng;
    archive.read("trainer/counters", counters);
    s.env_steps = counters[0].item<int64_t>();
    s.last_checkpoint = s.env_steps;
    s.collector->set_counts(counters[1].item<int64_t>(), counters[2].item<int64_t>());
    s.stat_count = counters[3].item<int64_t>();
    archive.read("trainer/stat_sum", sums);
    const std::vector<std::string> names = s.algo->stat_names();
    if (sums.numel() != static_cast<int64_t>(names.size()))
      throw core::Error("", "trainer/stat_sum", "written by another method");
    int64_t k = 0;
    for (const auto& key : names) s.stat_sum[key] = sums[k++].item<double>();
    torch::Tensor tally;  // absent in checkpoints from before the metric: a fresh tally
    if (archive.try_read("trainer/reward_tally", tally)) {
      if (tally.numel() != 4) throw core::Error("", "trainer/reward_tally", "expected 4 values");
      s.collector->set_reward_tally({tally[0].item<double>(), tally[1].item<double>(),
                                     static_cast<int64_t>(tally[2].item<double>()),
                                     static_cast<int64_t>(tally[3].item<double>())});
    }
    archive.read("trainer/elapsed", elapsed);
    s.elapsed_before = elapsed[0].item<double>();
    archive.read("trainer/rng", rng);
    archive.read("trainer/torch_rng", torch_rng);
    s.collector->load(archive);
    s.rng = rng_from(rng);
    set_generator_state(torch_rng);
  });
  if (s.group) s.group->broadcast(s.algo->state_buffers());  // one set of networks, rank 0's
  s.policy->invalidate();
  s.resumed = true;
  // Rows logged after the checkpoint (a crash, not a clean stop) would repeat: drop them, and
  // any row cut short. The env_steps column decides (columns are in name order).
  const std::string metrics = s.run_dir + "/metrics.csv";
  if (s.lead() && fs::exists(metrics)) {
    std::ifstream in(metrics);
    std::string header, line, kept;
    std::getline(in, header);
    const std::vector<std::string> names = core::split_csv(header);
    const auto found = std::find(names.begin(), names.end(), "env_steps");
    if (found == names.end())
      throw core::Error(metrics, "env_steps", "no such column in the header");
    const auto column = static_cast<size_t>(found - names.begin());
    kept = header + "\n";
    while (std::getline(in, line)) {
      const std::vector<std::string> cells = core::split_csv(line);
      if (cells.size() != names.size()) continue;  // cut short
      char* end = nullptr;
      const double steps = std::strtod(cells[column].c_str(), &end);
      if (end != cells[column].c_str() && steps <= static_cast<double>(s.env_steps))
        kept += line + "\n";
    }
    core::write_file_atomic(metrics, kept);
  }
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
             TrainStatus now = t;              // rates over the sitting so far,
             now.sitting_seconds = seconds();  // evaluations included
             s.log_row(s.last_eval, now);
             s.keep_best(s.last_eval);
             if (s.lead() && s.evaluation_hook)
               s.evaluation_hook({s.env_steps, s.last_eval, *s.actor, s.events.get()});
             // A crash between an evaluation and the next checkpoint.
             if (core::failpoint("trainer.kill_after_evaluation")) std::raise(SIGKILL);
           })},
      {kCheckpointHook,
       std::make_shared<PeriodicHook>(s.train.checkpoint_every, PeriodicHook::AtEnd::kAlways,
                                      [&](const TrainStatus&) { checkpoint(); })}};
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
