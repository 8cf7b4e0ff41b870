#include "algos/trainer.h"

#include <ATen/CPUGeneratorImpl.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>

#include "algos/bc.h"
#include "algos/methods.h"
#include "algos/policy.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/metrics.h"
#include "core/progress.h"
#include "core/rng.h"
#include "envs/vec_env.h"
#include "models/da_networks.h"
#include "models/registry.h"

namespace itorl::algos {
namespace fs = std::filesystem;

std::atomic<bool>& stop_requested() {
  static std::atomic<bool> flag{false};
  return flag;
}

namespace {

models::ModelSpec model_spec(const core::DemoSet& demos) {
  models::ModelSpec spec;
  spec.observation_dim = demos.spec.observation_dim;
  spec.action_dim = demos.spec.action_dim;
  spec.task_param_dim = demos.spec.task_param_dim;
  // Normalisation from the training demos' states, measured once at start-up.
  const auto S = static_cast<size_t>(spec.observation_dim);
  std::vector<double> sum(S, 0), sq(S, 0);
  double n = 0;
  for (int i : demos.indices(core::kSplitTrain)) {
    const auto& o = demos.demos[static_cast<size_t>(i)].observations;
    for (Eigen::Index r = 0; r < o.rows(); ++r, ++n)
      for (size_t c = 0; c < S; ++c) {
        sum[c] += o(r, static_cast<Eigen::Index>(c));
        sq[c] += o(r, static_cast<Eigen::Index>(c)) * o(r, static_cast<Eigen::Index>(c));
      }
  }
  for (size_t c = 0; c < S; ++c) {
    const double mean = n > 0 ? sum[c] / n : 0;
    spec.observation_mean.push_back(static_cast<float>(mean));
    spec.observation_std.push_back(
        static_cast<float>(n > 0 ? std::sqrt(std::max(0.0, sq[c] / n - mean * mean)) : 1));
  }
  return spec;
}

// The architecture a config section names (`actor.arch`, `critic.arch`) and its options.
std::string arch(const nlohmann::json& config, const char* section) {
  return config.at(section).value("arch", std::string());
}
// The critic architecture of a SAC method: it must have one.
std::string sac_critic_arch(const nlohmann::json& config, const Method& m) {
  std::string c = arch(config, "critic");
  if (c.empty())
    throw core::Error("", "critic.arch", "method " + m.name + " (SAC) needs a critic architecture");
  return c;
}
nlohmann::json arch_options(const nlohmann::json& config, const char* section) {
  nlohmann::json options = config.at(section);
  options.erase("arch");
  return options;
}

torch::Tensor generator_state() { return at::detail::getDefaultCPUGenerator().get_state(); }
void set_generator_state(const torch::Tensor& s) {
  at::Generator generator = at::detail::getDefaultCPUGenerator();  // a handle to the global one
  generator.set_state(s);
}

torch::Tensor rng_tensor(const core::Rng& rng) {
  const auto st = rng.state();
  std::vector<int64_t> v(st.begin(), st.end());
  return torch::tensor(v, torch::kLong);
}
core::Rng rng_from(const torch::Tensor& t) {
  core::Rng r;
  core::Rng::State st{};
  for (size_t i = 0; i < st.size(); ++i)
    st[i] = static_cast<uint64_t>(t[static_cast<int64_t>(i)].item<int64_t>());
  r.set_state(st);
  return r;
}

}  // namespace

void check_networks(const nlohmann::json& config, int observation_dim, int action_dim,
                    int task_param_dim) {
  models::ModelSpec spec;
  spec.observation_dim = observation_dim;
  spec.action_dim = action_dim;
  spec.task_param_dim = task_param_dim;
  spec.observation_mean.assign(static_cast<size_t>(observation_dim), 0.0f);
  spec.observation_std.assign(static_cast<size_t>(observation_dim), 1.0f);
  auto& registry = models::Registry::global();
  const Method& m = method(config.at("method").get<std::string>());
  // Each section's errors name it: "actor.heads", not "heads".
  auto build = [&](const char* section, const auto& make) {
    const std::string name = arch(config, section);
    try {
      make(name, arch_options(config, section));
    } catch (const core::Error& e) {
      throw core::Error(e.file(),
                        e.field().empty() ? std::string(section) : section + ("." + e.field()),
                        "(" + name + ") " + e.message());
    } catch (const c10::Error& e) {
      throw core::Error("", section, name + ": cannot build: " + e.what_without_backtrace());
    } catch (const std::exception& e) {
      throw core::Error("", section, name + ": cannot build: " + e.what());
    }
  };
  build("actor", [&](const std::string& name, const nlohmann::json& options) {
    registry.make_actor(name, spec, options);
  });
  if (m.algorithm == "bc") return;
  sac_critic_arch(config, m);
  build("critic", [&](const std::string& name, const nlohmann::json& options) {
    registry.make_critic(name, spec, options);
  });
}

std::shared_ptr<models::Actor> make_run_actor(const nlohmann::json& config,
                                              const core::DemoSet& demos) {
  return models::Registry::global().make_actor(arch(config, "actor"), model_spec(demos),
                                               arch_options(config, "actor"));
}

void load_actor(const std::string& checkpoint, models::Actor& actor) {
  try {
    torch::serialize::InputArchive archive, sub;
    archive.load_from(checkpoint);
    archive.read("actor", sub);
    load_checked(sub, actor, "actor");
  } catch (const core::Error& e) {
    throw core::Error(checkpoint, e.field(), e.message());
  } catch (const c10::Error& e) {
    throw core::Error(checkpoint, "actor",
                      std::string("cannot load (truncated, or another architecture?): ") +
                          e.what_without_backtrace());
  }
}

// An episode in progress: enough to rebuild it exactly (reset, then replay its actions).
struct Episode {
  int demo = 0;
  uint64_t seed = 0;
  std::vector<double> start;
  std::vector<float> actions;
};

struct Trainer::State {
  nlohmann::json config;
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
  std::shared_ptr<models::Critic> critic1;  // null without a critic (BC)
  std::unique_ptr<Algorithm> algo;          // SAC or BC
  std::unique_ptr<envs::VecEnv> vec;
  std::unique_ptr<DemoPolicy> policy;
  core::Rng rng;
  std::vector<Episode> episodes;
  core::MatrixRF observations;
  int64_t env_steps = 0, finished = 0, successes = 0;
  std::map<std::string, double> stat_sum;
  int64_t stat_count = 0;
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

  void start_episode(int i);  // draws a new episode for env i and resets it
  void reset_env(int i);      // resets env i to episodes[i] (its demo, start and seed)
  void collect();
  void update();
  nlohmann::json evaluate_now();
  void log_row(const nlohmann::json& eval, double seconds, int64_t steps_this_sitting,
               int64_t updates_this_sitting);
};

Trainer::Trainer(const nlohmann::json& config, std::shared_ptr<const core::DemoSet> demos,
                 std::string run_dir)
    : s_(std::make_unique<State>()) {
  State& s = *s_;
  s.config = config;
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
  RewardOptions reward_options = config.at("reward").get<RewardOptions>();
  s.reward = ImitatorReward(reward_options);
  s.replay = std::make_unique<ReplayBuffer>(s.train_demos, config.at("replay").get<ReplayOptions>(),
                                            s.reward);

  const auto spec = model_spec(*s.demos);
  auto& registry = models::Registry::global();
  const Method& m = method(config.at("method").get<std::string>());
  s.actor = registry.make_actor(arch(config, "actor"), spec, arch_options(config, "actor"));
  if (m.algorithm == "bc") {
    s.algo = std::make_unique<BC>(s.actor, config.at("bc").get<BcOptions>());
  } else {
    const std::string c = sac_critic_arch(config, m);
    const nlohmann::json options = arch_options(config, "critic");
    auto critic = [&] { return registry.make_critic(c, spec, options); };
    // One statement each: the order of construction draws the initial weights, and the order
    // in which function arguments are evaluated is up to the compiler.
    s.critic1 = critic();
    auto critic2 = critic(), target1 = critic(), target2 = critic();
    s.algo = std::make_unique<SAC>(s.actor, s.critic1, critic2, target1, target2, spec.action_dim,
                                   s.sac_options);
  }
  std::vector<std::unique_ptr<envs::Env>> list;
  for (int i = 0; i < s.train.envs; ++i) list.push_back(s.suite->make_env());
  s.vec = std::make_unique<envs::VecEnv>(std::move(list), 0, s.threads);
  s.policy = std::make_unique<DemoPolicy>(*s.actor);
  s.episodes.resize(static_cast<size_t>(s.train.envs));
  s.observations.resize(s.train.envs, spec.observation_dim);
  for (int i = 0; i < s.train.envs; ++i) s.start_episode(i);
}

Trainer::~Trainer() = default;

int64_t Trainer::env_steps() const { return s_->env_steps; }

void Trainer::limit_sitting(double minutes) {
  if (!(minutes > 0)) throw core::Error("", "--minutes", "must be positive");
  s_->sitting_minutes = minutes;
}

bool Trainer::finished() const { return s_->run_over; }

double Trainer::elapsed_seconds() const { return s_->elapsed(); }

std::pair<int64_t, int64_t> Trainer::parameter_counts() const {
  return {models::parameter_count(*s_->actor),
          s_->critic1 ? models::parameter_count(*s_->critic1) : 0};
}

void Trainer::State::start_episode(int i) {
  Episode& e = episodes[static_cast<size_t>(i)];
  e.demo = static_cast<int>(rng.below(train_demos.size()));
  e.seed = rng.next();
  const core::Demo& d = *train_demos[static_cast<size_t>(e.demo)];
  // A random demo state with noise on the position (paper App. C.2).
  const auto t = static_cast<Eigen::Index>(rng.below(static_cast<uint64_t>(d.length())));
  e.start.clear();
  for (size_t k = 0; k < d.task.start.size(); ++k)
    e.start.push_back(d.features(t, static_cast<Eigen::Index>(k)) +
                      train.start_noise * rng.normal());
  e.actions.clear();
  reset_env(i);
}

void Trainer::State::reset_env(int i) {
  const Episode& e = episodes[static_cast<size_t>(i)];
  const core::Demo& d = *train_demos[static_cast<size_t>(e.demo)];
  envs::Task task;
  task.info = d.task;
  task.demo = &d;
  task.start = e.start;
  observations.row(i) = vec->env(i).reset(task, e.seed).transpose();
}

void Trainer::State::collect() {
  const int N = train.envs;
  core::MatrixRF actions(N, suite->spec().action_dim);
  if (env_steps < train.warmup_steps) {
    for (Eigen::Index i = 0; i < actions.size(); ++i)
      actions.data()[i] = static_cast<float>(rng.uniform(-1, 1));
  } else {
    std::vector<const core::Demo*> current;
    for (const auto& e : episodes) current.push_back(train_demos[static_cast<size_t>(e.demo)]);
    policy->set_demos(current);
    actions = policy->act(observations, false);
  }
  std::vector<Eigen::VectorXf> features(static_cast<size_t>(N));
  for (int i = 0; i < N; ++i) features[static_cast<size_t>(i)] = vec->env(i).features();
  const auto results = vec->step(actions);
  for (int i = 0; i < N; ++i) {
    Episode& e = episodes[static_cast<size_t>(i)];
    const auto& r = results[static_cast<size_t>(i)];
    const core::Demo& d = *train_demos[static_cast<size_t>(e.demo)];
    const float rew = static_cast<float>(
        reward(d, features[static_cast<size_t>(i)].data(), actions.row(i).data(), r.reward));
    replay->add(e.demo, observations.row(i).data(), actions.row(i).data(), rew,
                r.observation.data(), r.terminated);
    for (Eigen::Index k = 0; k < actions.cols(); ++k) e.actions.push_back(actions(i, k));
    observations.row(i) = r.observation.transpose();
    if (r.terminated || r.truncated) {
      ++finished;
      successes += r.info.success;
      start_episode(i);
    }
  }
  env_steps += N;
}

void Trainer::State::update() {
  for (int u = 0; u < train.updates_per_collect; ++u) {
    const Batch batch = replay->sample(sac_options.batch_size, rng, !algo->interacts());
    for (const auto& [k, v] : algo->update(batch)) stat_sum[k] += v;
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

void Trainer::State::log_row(const nlohmann::json& eval_json, double seconds,
                             int64_t steps_this_sitting, int64_t updates_this_sitting) {
  std::map<std::string, double> row{
      {"env_steps", static_cast<double>(env_steps)},
      {"updates", static_cast<double>(algo->updates())},
      {"episodes", static_cast<double>(finished)},
      {"train_success", finished ? static_cast<double>(successes) / finished : 0.0},
      {"env_steps_per_s", seconds > 0 ? steps_this_sitting / seconds : 0.0},
      {"updates_per_s", seconds > 0 ? updates_this_sitting / seconds : 0.0},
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
  fs::create_directories(s.run_dir + "/checkpoints");
  const std::string path = s.run_dir + "/checkpoints/latest.pt";
  core::AtomicFile out(path);
  torch::serialize::OutputArchive archive;
  s.algo->save(archive);
  s.replay->save(archive);
  archive.write("trainer/counters",
                torch::tensor({s.env_steps, s.finished, s.successes, s.stat_count}, torch::kLong));
  std::vector<double> sums;
  for (const auto& key : s.algo->stat_names()) sums.push_back(s.stat_sum[key]);
  archive.write("trainer/stat_sum", torch::tensor(sums, torch::kDouble));
  archive.write("trainer/elapsed", torch::tensor({s.elapsed()}, torch::kDouble));
  archive.write("trainer/rng", rng_tensor(s.rng));
  archive.write("trainer/torch_rng", generator_state());
  for (size_t i = 0; i < s.episodes.size(); ++i) {
    const Episode& e = s.episodes[i];
    const std::string p = "episode/" + std::to_string(i) + "/";
    archive.write(
        p + "demo_seed",
        torch::tensor({static_cast<int64_t>(e.demo), static_cast<int64_t>(e.seed)}, torch::kLong));
    archive.write(p + "start", torch::tensor(e.start, torch::kDouble));
    archive.write(p + "actions",
                  torch::tensor(e.actions.empty() ? std::vector<float>{} : e.actions));
  }
  archive.save_to(out.temp_path());
  out.commit();
}

void Trainer::resume() {
  State& s = *s_;
  const std::string path = s.run_dir + "/checkpoints/latest.pt";
  if (!fs::exists(path)) throw core::Error(path, "", "no checkpoint to resume from");
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    s.algo->load(archive);
    s.replay->load(archive);
    torch::Tensor counters, sums, elapsed, rng, torch_rng;
    archive.read("trainer/counters", counters);
    s.env_steps = counters[0].item<int64_t>();
    s.finished = counters[1].item<int64_t>();
    s.successes = counters[2].item<int64_t>();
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
    for (size_t i = 0; i < s.episodes.size(); ++i) {
      Episode& e = s.episodes[i];
      const std::string p = "episode/" + std::to_string(i) + "/";
      torch::Tensor ds, start, actions;
      archive.read(p + "demo_seed", ds);
      archive.read(p + "start", start);
      archive.read(p + "actions", actions);
      e.demo = static_cast<int>(ds[0].item<int64_t>());
      e.seed = static_cast<uint64_t>(ds[1].item<int64_t>());
      if (e.demo < 0 || e.demo >= static_cast<int>(s.train_demos.size()))
        throw core::Error(path, p + "demo_seed", "demo index out of range for this run's demos");
      e.start.assign(start.data_ptr<double>(), start.data_ptr<double>() + start.numel());
      e.actions.assign(actions.data_ptr<float>(), actions.data_ptr<float>() + actions.numel());
      // Rebuild the episode exactly: reset with its seed and start, replay its actions.
      s.reset_env(static_cast<int>(i));
      const int A = s.suite->spec().action_dim;
      for (size_t t = 0; t + static_cast<size_t>(A) <= e.actions.size();
           t += static_cast<size_t>(A)) {
        const Eigen::Map<const Eigen::VectorXf> a(e.actions.data() + t, A);
        s.observations.row(static_cast<Eigen::Index>(i)) =
            s.vec->env(static_cast<int>(i)).step(a).observation.transpose();
      }
    }
    s.rng = rng_from(rng);
    set_generator_state(torch_rng);
  } catch (const core::Error& e) {
    throw core::Error(path, e.field(), e.message());
  } catch (const c10::Error& e) {
    throw core::Error(
        path, "",
        std::string("cannot resume (truncated, or made by another configuration?): ") +
            e.what_without_backtrace());
  }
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
  const int64_t steps0 = s.env_steps, updates0 = s.algo->updates();
  auto seconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  core::Progress progress("train", s.train.env_steps, "steps", 2.0);
  progress.set_start(s.env_steps);
  {
    double limit = -1;  // seconds this sitting may train: the run's budget and --minutes
    if (s.train.max_minutes > 0) limit = std::max(0.0, 60 * s.train.max_minutes - s.elapsed());
    if (s.sitting_minutes > 0)
      limit = limit < 0 ? 60 * s.sitting_minutes : std::min(limit, 60 * s.sitting_minutes);
    progress.set_time_limit(limit);
  }
  nlohmann::json last_eval;
  auto crossed = [&](int64_t before, int64_t every) {
    return every > 0 && before / every != s.env_steps / every;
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
    if (s.algo->interacts()) {
      s.collect();
      if (s.env_steps >= s.train.warmup_steps) s.update();
    } else {
      // Learning from the demos alone: the step counter follows SAC's schedule (the env steps
      // at which SAC would have made as many updates), so curves share their x-axis.
      s.env_steps += s.train.envs;
      s.update();
    }
    if (crossed(before, s.train.eval_every)) {
      last_eval = s.evaluate_now();
      s.log_row(last_eval, seconds(), s.env_steps - steps0, s.algo->updates() - updates0);
    }
    if (crossed(before, s.train.checkpoint_every)) checkpoint();
    char note[160];
    std::snprintf(note, sizeof note, "updates %lld  %.1f upd/s  train success %.2f%s",
                  static_cast<long long>(s.algo->updates()),
                  (s.algo->updates() - updates0) / std::max(1e-9, seconds()),
                  s.finished ? static_cast<double>(s.successes) / s.finished : 0.0,
                  last_eval.contains("seen")
                      ? ("  eval seen " +
                         std::to_string(last_eval["seen"]["success"].get<double>()).substr(0, 4))
                            .c_str()
                      : "");
    progress.update(s.env_steps, note);
  }
  progress.finish();
  if (s.env_steps >= s.train.env_steps) s.run_over = true;
  if (!stopped && (last_eval.empty() || last_eval["env_steps"].get<int64_t>() != s.env_steps)) {
    last_eval = s.evaluate_now();
    s.log_row(last_eval, seconds(), s.env_steps - steps0, s.algo->updates() - updates0);
  }
  checkpoint();
  s.elapsed_before = s.elapsed();
  s.sitting.reset();
  return last_eval;
}

}  // namespace itorl::algos
