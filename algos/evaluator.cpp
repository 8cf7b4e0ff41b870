#include "algos/evaluator.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "algos/policy.h"
#include "core/error.h"
#include "core/rng.h"
#include "envs/vec_env.h"

namespace itorl::algos {

std::string report_name(const std::string& split) {
  return split == core::kSplitTrain ? "seen" : split;
}

namespace {

// A learned actor as an EvalPolicy: DemoPolicy's cached demo encoding, deterministic actions.
class ActorPolicy : public EvalPolicy {
 public:
  ActorPolicy(models::Actor& actor, models::ActionBounds bounds)
      : policy_(actor, std::move(bounds)) {}
  void set_demos(const std::vector<const core::Demo*>& demos) override { policy_.set_demos(demos); }
  core::MatrixRF act(const core::MatrixRF& observations,
                     const std::vector<const envs::Env*>&) override {
    torch::Tensor w;
    core::MatrixRF a = policy_.act(observations, true, &w);
    has_attention_ = w.defined();
    if (has_attention_) {
      w = w.to(torch::kFloat).contiguous();
      attention_.resize(w.size(0), w.size(1));
      std::copy(w.data_ptr<float>(), w.data_ptr<float>() + w.numel(), attention_.data());
    }
    return a;
  }
  bool last_attention(core::MatrixRF& weights) const override {
    if (has_attention_) weights = attention_;
    return has_attention_;
  }

 private:
  DemoPolicy policy_;
  core::MatrixRF attention_;
  bool has_attention_ = false;
};

// The attention diagnostic of one step of env i: where the last layer's attention peaks over
// the demo's steps against the observation floor's and the feature-space pick.
void count_attention(SplitResult& r, const core::MatrixRF& weights, int i, const core::Demo& demo,
                     const float* observation, const Eigen::VectorXf& features) {
  const int T = demo.length();
  if (T < 1 || weights.cols() < T || i >= weights.rows()) return;
  Eigen::Index peak = 0;
  weights.row(i).head(T).maxCoeff(&peak);
  ++r.attention_steps;
  r.attention_at_observation += core::nearest_observation(demo, observation) == peak;
  if (features.size() == demo.features.cols())
    r.attention_at_features += core::nearest_step(demo, features.data()) == peak;
}

// Episode `episode`'s start `options.start_offset` away from its demo's, from a stream of its
// own (its obstacles keep seed + episode), drawn again while the env refuses it (on a wall).
std::vector<double> offset_start(const envs::Env& env, const core::Demo& demo,
                                 const EvalOptions& options, uint64_t episode, int& skipped) {
  constexpr uint64_t kOffsetStream = 0x0ff5e7;
  constexpr int kMaxDraws = 1000;
  core::Rng rng = core::Rng(options.seed + episode).split(kOffsetStream);
  for (int draw = 0; draw < kMaxDraws; ++draw) {
    if (auto start = env.offset_start(demo, options.start_offset, rng)) return *start;
    ++skipped;
  }
  throw core::Error("", "eval.start_offset",
                    "no start within " + std::to_string(options.start_offset) +
                        " of the demo's start is clear of walls in " + std::to_string(kMaxDraws) +
                        " draws (the demo starts on a wall?)");
}

}  // namespace

void validate(const TrackOptions& options) {
  if (options.match != "features" && options.match != "observation")
    throw core::Error("", "track.match",
                      "expected \"features\" (the env's feature space, R_Itor's) or "
                      "\"observation\" (what the policies observe), got \"" +
                          options.match + "\"");
}

TrackPolicy::TrackPolicy(TrackOptions options) {
  validate(options);
  match_observation_ = options.match == "observation";
}

core::MatrixRF TrackPolicy::act(const core::MatrixRF& observations,
                                const std::vector<const envs::Env*>& envs) {
  if (envs.size() != demos_.size() || observations.rows() != static_cast<Eigen::Index>(envs.size()))
    throw core::Error("", "track", "one demo and one env per observation");
  core::MatrixRF actions;
  for (size_t i = 0; i < envs.size(); ++i) {
    const core::Demo& demo = *demos_[i];
    if (demo.length() == 0) throw core::Error("", "track", "a demo of 0 steps has no action");
    if (i == 0) actions.resize(observations.rows(), demo.actions.cols());
    const auto row = static_cast<Eigen::Index>(i);
    if (match_observation_) {
      if (observations.cols() != demo.observations.cols())
        throw core::Error("", "track",
                          "the env observes " + std::to_string(observations.cols()) +
                              " values, the demo " + std::to_string(demo.observations.cols()));
      // Row-major: the row's S values are contiguous.
      actions.row(row) = demo.actions.row(core::nearest_observation(demo, &observations(row, 0)));
      continue;
    }
    const Eigen::VectorXf f = envs[i]->features();
    if (f.size() != demo.features.cols())
      throw core::Error("", "track",
                        "the env has " + std::to_string(f.size()) + " features, the demo " +
                            std::to_string(demo.features.cols()));
    actions.row(row) = demo.actions.row(core::nearest_step(demo, f.data()));
  }
  return actions;
}

std::map<std::string, SplitResult> evaluate(models::Actor& actor, const envs::TaskSuite& suite,
                                            const core::DemoSet& demos, const EvalOptions& options,
                                            int threads, const std::string& only_split) {
  return evaluate(actor, action_bounds(suite.spec()), suite, demos, options, threads, only_split);
}

std::map<std::string, SplitResult> evaluate(models::Actor& actor,
                                            const models::ActionBounds& bounds,
                                            const envs::TaskSuite& suite,
                                            const core::DemoSet& demos, const EvalOptions& options,
                                            int threads, const std::string& only_split) {
  return means_of(evaluate_sums(actor, bounds, suite, demos, options, threads, only_split, {}));
}

std::map<std::string, SplitResult> evaluate(EvalPolicy& policy, const envs::TaskSuite& suite,
                                            const core::DemoSet& demos, const EvalOptions& options,
                                            int threads, const std::string& only_split) {
  return means_of(evaluate_sums(policy, suite, demos, options, threads, only_split, {}));
}

std::map<std::string, SplitResult> evaluate_sums(models::Actor& actor,
                                                 const models::ActionBounds& bounds,
                                                 const envs::TaskSuite& suite,
                                                 const core::DemoSet& demos,
                                                 const EvalOptions& options, int threads,
                                                 const std::string& only_split, EvalShard shard) {
  ActorPolicy policy(actor, bounds);
  return evaluate_sums(policy, suite, demos, options, threads, only_split, shard);
}

std::map<std::string, SplitResult> means_of(std::map<std::string, SplitResult> sums) {
  for (auto& [split, r] : sums)
    if (r.episodes > 0) {
      r.success /= r.episodes;
      r.ret /= r.episodes;
      r.length /= r.episodes;
    }
  return sums;
}

std::map<std::string, SplitResult> evaluate_sums(EvalPolicy& policy, const envs::TaskSuite& suite,
                                                 const core::DemoSet& demos,
                                                 const EvalOptions& options, int threads,
                                                 const std::string& only_split, EvalShard shard) {
  if (shard.count < 1 || shard.index < 0 || shard.index >= shard.count)
    throw core::Error("", "eval", "bad evaluation part");
  if (options.envs < 1) throw core::Error("", "eval.envs", "must be >= 1");
  if (!(options.start_offset >= 0 && std::isfinite(options.start_offset)))
    throw core::Error("", "eval.start_offset", "must be a finite range >= 0");
  std::map<std::string, SplitResult> results;
  // With records: each map's training demos, whose ends an episode's last state is measured to.
  std::map<int, std::vector<int>> train_by_map;
  if (options.records)
    for (const int t : demos.indices(core::kSplitTrain))
      train_by_map[demos.demos[static_cast<size_t>(t)].task.map_id].push_back(t);
  std::vector<std::unique_ptr<envs::Env>> list;
  for (int i = 0; i < options.envs; ++i) list.push_back(suite.make_env());
  envs::VecEnv vec(std::move(list), 0, threads);
  for (const auto& split : core::split_names()) {
    if (!only_split.empty() && report_name(split) != only_split && split != only_split) continue;
    std::vector<int> indices = demos.indices(split);
    if (indices.empty()) continue;
    // An even spread over the split when it has more demos than episodes.
    // Episode j: the j-th chosen demo, obstacles from seed + j; this part's episodes only.
    // With a demo shift, the policy of episode j gets the demo `demo_shift` places further.
    std::vector<int> chosen, handed;
    std::vector<uint64_t> episode;
    const std::vector<int> places =
        spread_evenly(static_cast<int>(indices.size()), options.episodes);
    const auto size = static_cast<int64_t>(indices.size());
    for (int j = 0; j < static_cast<int>(places.size()); ++j)
      if (j % shard.count == shard.index) {
        const int64_t at = places[static_cast<size_t>(j)];
        chosen.push_back(indices[static_cast<size_t>(at)]);
        handed.push_back(
            indices[static_cast<size_t>(((at + options.demo_shift) % size + size) % size)]);
        episode.push_back(static_cast<uint64_t>(j));
      }
    SplitResult r;
    r.failure = suite.spec().failure;
    r.start_offset = options.start_offset;
    std::vector<EpisodeRecord> split_records;
    std::vector<double> episode_return(options.records ? chosen.size() : 0, 0.0);
    for (size_t first = 0; first < chosen.size(); first += static_cast<size_t>(options.envs)) {
      const int m = static_cast<int>(
          std::min<size_t>(static_cast<size_t>(options.envs), chosen.size() - first));
      std::vector<const core::Demo*> episode_demos;
      core::MatrixRF obs(m, suite.spec().observation_dim);
      for (int i = 0; i < m; ++i) {
        const size_t k = first + static_cast<size_t>(i);
        const core::Demo* d = &demos.demos[static_cast<size_t>(chosen[k])];
        episode_demos.push_back(&demos.demos[static_cast<size_t>(handed[k])]);
        envs::Task t;
        t.info = d->task;
        t.demo = d;
        if (options.start_offset > 0)
          t.start = offset_start(vec.env(i), *d, options, episode[k], r.skipped_starts);
        obs.row(i) = vec.env(i).reset(t, options.seed + episode[k]).transpose();
      }
      policy.set_demos(episode_demos);
      std::vector<const envs::Env*> batch_envs;
      for (int i = 0; i < m; ++i) batch_envs.push_back(&vec.env(i));
      std::vector<bool> done(static_cast<size_t>(m), false);
      // With records: each episode's furthest step along its task's demo (not the handed one).
      std::vector<int> furthest(static_cast<size_t>(m), 0);
      const auto task_demo = [&](int i) -> const core::Demo& {
        return demos.demos[static_cast<size_t>(chosen[first + static_cast<size_t>(i)])];
      };
      const auto advance = [&](int i) {
        const Eigen::VectorXf f = vec.env(i).features();
        if (f.size() != task_demo(i).features.cols())
          throw core::Error("", "eval",
                            "the env has " + std::to_string(f.size()) + " features, the demo " +
                                std::to_string(task_demo(i).features.cols()));
        int& best = furthest[static_cast<size_t>(i)];
        best = std::max(best, core::nearest_step(task_demo(i), f.data()));
      };
      if (options.records)
        for (int i = 0; i < m; ++i) advance(i);
      int remaining = m;
      core::MatrixRF attention;
      while (remaining > 0) {
        const core::MatrixRF actions = policy.act(obs, batch_envs);
        // Finished envs are not stepped: only the live ones, each on its own.
        std::vector<int> live;
        for (int i = 0; i < m; ++i)
          if (!done[static_cast<size_t>(i)]) live.push_back(i);
        if (policy.last_attention(attention))
          for (const int i : live)
            count_attention(r, attention, i, *episode_demos[static_cast<size_t>(i)],
                            obs.row(i).data(), vec.env(i).features());
        std::vector<envs::StepResult> steps(live.size());
        for (size_t k = 0; k < live.size(); ++k)
          steps[k] = vec.env(live[k]).step(actions.row(live[k]).transpose());
        for (size_t k = 0; k < live.size(); ++k) {
          const int i = live[k];
          obs.row(i) = steps[k].observation.transpose();
          r.ret += steps[k].reward;
          if (options.records) {
            advance(i);
            episode_return[first + static_cast<size_t>(i)] += steps[k].reward;
          }
          if (steps[k].terminated || steps[k].truncated) {
            done[static_cast<size_t>(i)] = true;
            --remaining;
            const envs::StepInfo& info = steps[k].info;
            const char* outcome = info.success         ? "success"
                                  : info.failed        ? r.failure.c_str()
                                  : steps[k].truncated ? "time_limit"
                                                       : "ended";
            r.success += info.success ? 1 : 0;
            r.failed += !info.success && info.failed ? 1 : 0;
            r.time_limit += !info.success && !info.failed && steps[k].truncated ? 1 : 0;
            r.length += vec.env(i).steps();
            ++r.episodes;
            if (options.records) {
              const core::Demo& d = task_demo(i);
              const Eigen::VectorXf f = vec.env(i).features();
              const auto to_end = [&f](const core::Demo& x) -> double {
                return (f - x.features.row(x.length()).transpose()).norm();
              };
              EpisodeRecord e;
              e.split = report_name(split);
              e.episode = static_cast<int>(episode[first + static_cast<size_t>(i)]);
              e.demo = chosen[first + static_cast<size_t>(i)];
              e.map_id = d.task.map_id;
              e.demo_steps = d.length();
              e.outcome = outcome;
              e.steps = vec.env(i).steps();
              e.ret = episode_return[first + static_cast<size_t>(i)];
              e.reached =
                  d.length() > 0 ? (furthest[static_cast<size_t>(i)] + 1.0) / d.length() : 0.0;
              e.final_distance = to_end(d);
              double other = std::numeric_limits<double>::infinity();
              if (const auto it = train_by_map.find(d.task.map_id); it != train_by_map.end())
                for (const int t : it->second) {
                  if (t == e.demo) continue;
                  other = std::min(other, to_end(demos.demos[static_cast<size_t>(t)]));
                }
              e.other_end_distance =
                  std::isinf(other) ? std::numeric_limits<double>::quiet_NaN() : other;
              split_records.push_back(std::move(e));
            }
          }
        }
      }
    }
    results[report_name(split)] = r;
    if (options.records) {
      std::sort(
          split_records.begin(), split_records.end(),
          [](const EpisodeRecord& a, const EpisodeRecord& b) { return a.episode < b.episode; });
      options.records->insert(options.records->end(), split_records.begin(), split_records.end());
    }
  }
  return results;
}

double SplitResult::success_se() const {
  if (episodes <= 0) return 0.0;
  return std::sqrt(std::max(0.0, success * (1 - success)) / episodes);
}

nlohmann::json to_json(const std::map<std::string, SplitResult>& results, int64_t step) {
  nlohmann::json j{{"env_steps", step}};
  if (!results.empty()) j["failure"] = results.begin()->second.failure;
  for (const auto& [split, r] : results) {
    j[split] = {{"success", r.success},
                {"success_se", r.success_se()},
                {"return", r.ret},
                {"length", r.length},
                {"episodes", r.episodes}};
    j[split][r.failure] = r.failed;
    j[split]["time_limit"] = r.time_limit;
    if (r.start_offset > 0) {
      j[split]["start_offset"] = r.start_offset;
      j[split]["skipped_starts"] = r.skipped_starts;
    }
    if (r.attention_steps > 0) {
      // (a structured binding cannot be captured before C++20: clang refuses it)
      const auto steps = static_cast<double>(r.attention_steps);
      const auto share = [steps](int64_t k) { return static_cast<double>(k) / steps; };
      j[split]["attention_at_observation"] = share(r.attention_at_observation);
      j[split]["attention_at_features"] = share(r.attention_at_features);
      j[split]["attention_steps"] = r.attention_steps;
    }
  }
  return j;
}

std::vector<double> episode_start(const envs::Env& env, const core::Demo& demo,
                                  const EvalOptions& options, uint64_t episode) {
  if (!(options.start_offset > 0)) return {};
  int skipped = 0;
  return offset_start(env, demo, options, episode, skipped);
}

std::vector<int> spread_evenly(int n, int k) {
  const int m = std::max(0, std::min(k, n));
  std::vector<int> out(static_cast<size_t>(m));
  for (int j = 0; j < m; ++j)
    out[static_cast<size_t>(j)] = static_cast<int>(static_cast<int64_t>(j) * n / m);
  return out;
}

}  // namespace itorl::algos
