#include "python/gym_env.h"

#include <algorithm>
#include <cmath>

#include "core/canvas.h"
#include "core/error.h"

namespace itorl::python {

namespace {

// The demo set's name for a split: evaluation reports "train" as "seen", and either is taken.
std::string split_of(const std::string& split) {
  return split == "seen" ? std::string(core::kSplitTrain) : split;
}

}  // namespace

GymEnv::GymEnv(std::shared_ptr<const envs::TaskSuite> suite,
               std::shared_ptr<const core::DemoSet> demos, uint64_t seed)
    : suite_(std::move(suite)), demos_(std::move(demos)), env_(suite_->make_env()), rng_(seed) {
  if (demos_->demos.empty())
    throw core::Error("", "demos", "none: an env draws its tasks from a demo set");
  for (const auto& name : core::split_names()) {
    Split split{demos_->indices(name), 0};
    for (const int i : split.indices)
      split.longest = std::max(split.longest, demos_->demos[static_cast<size_t>(i)].length());
    if (!split.indices.empty()) splits_.emplace(name, std::move(split));
  }
}

void GymEnv::check(const ResetOptions& options) const {
  const std::string split = split_of(options.split);
  const auto found = splits_.find(split);
  if (found == splits_.end()) {
    std::string have;
    for (const auto& [name, in_split] : splits_) have += (have.empty() ? "" : ", ") + name;
    throw core::Error(
        "", "split", "'" + options.split + "' has no demos here (splits with demos: " + have + ")");
  }
  const std::vector<int>& indices = found->second.indices;
  const auto size = static_cast<int>(indices.size());
  if (options.demo >= size)
    throw core::Error("", "demo",
                      std::to_string(options.demo) + " is past the " + std::to_string(size) +
                          " demos of split " + split);
  if (options.demo < -1) throw core::Error("", "demo", "must be a place in the split, or -1");
  if (options.start_step < 0) throw core::Error("", "start_step", "must be >= 0");
  if (!(options.start_noise >= 0 && options.start_noise <= kMaxStartNoise))
    throw core::Error("", "start_noise",
                      "expected a number in [0, " + core::format_number(kMaxStartNoise) +
                          "] (train.start_noise's range), got " +
                          core::format_number(options.start_noise));
  if (options.start_step == 0) return;
  if (options.demo >= 0) {
    const core::Demo& d =
        demos_->demos[static_cast<size_t>(indices[static_cast<size_t>(options.demo)])];
    if (options.start_step > d.length())
      throw core::Error("", "start_step",
                        std::to_string(options.start_step) + " is past the demo's " +
                            std::to_string(d.length()) + " steps");
  } else if (options.start_step > found->second.longest) {
    throw core::Error(
        "", "start_step",
        std::to_string(options.start_step) + " is past the end of every demo of split " + split);
  }
}

Eigen::VectorXf GymEnv::reset(std::optional<uint64_t> seed, const ResetOptions& options) {
  check(options);
  if (seed) rng_ = core::Rng(*seed);
  const std::vector<int>& indices = splits_.at(split_of(options.split)).indices;
  int place = options.demo;
  if (place < 0 && options.start_step == 0) {
    place = static_cast<int>(rng_.below(indices.size()));
  } else if (place < 0) {  // drawn among the demos long enough to start at that step
    std::vector<int> long_enough;
    for (size_t k = 0; k < indices.size(); ++k)
      if (demos_->demos[static_cast<size_t>(indices[k])].length() >= options.start_step)
        long_enough.push_back(static_cast<int>(k));
    place = long_enough[rng_.below(long_enough.size())];
  }
  const core::Demo& d = demos_->demos[static_cast<size_t>(indices[static_cast<size_t>(place)])];
  envs::Task task;
  task.info = d.task;
  task.demo = &d;
  if (options.start_step > 0 || options.start_noise > 0) {
    task.start = env_->start_state(d, options.start_step, options.start_noise, rng_);
    if (task.start.empty())
      throw core::Error("", "start_step",
                        "suite " + suite_->name() +
                            ": its envs start only at a demo's first state (no start_state)");
    for (double v : task.start)  // engines hold states as floats (Box2D)
      if (!std::isfinite(static_cast<float>(v)))
        throw core::Error("", "start_noise", "the start drawn is not finite as a float");
  }
  demo_ = -1;  // until the env has started
  Eigen::VectorXf observation = env_->reset(task, rng_.next());
  if (!observation.allFinite())
    throw core::Error("", "reset", "the env's first observation is not finite");
  demo_ = indices[static_cast<size_t>(place)];
  const Eigen::VectorXf f = env_->features();
  path_.assign(f.data(), f.data() + f.size());
  outcome_.clear();
  return observation;
}

envs::StepResult GymEnv::step(const Eigen::Ref<const Eigen::VectorXf>& action) {
  if (demo_ < 0) throw core::Error("", "step", "call reset() first");
  envs::StepResult r = env_->step(action);
  const Eigen::VectorXf f = env_->features();
  path_.insert(path_.end(), f.data(), f.data() + f.size());
  if (r.terminated || r.truncated)
    outcome_ = r.info.success  ? "success"
               : r.info.failed ? spec().failure
               : r.truncated   ? "time_limit"
                               : "ended";
  return r;
}

const core::Demo& GymEnv::demo() const {
  if (demo_ < 0) throw core::Error("", "demo", "no episode yet: call reset() first");
  return demos_->demos[static_cast<size_t>(demo_)];
}

core::MatrixRF GymEnv::path() const {
  const Eigen::Index F = spec().feature_dim;
  return Eigen::Map<const core::MatrixRF>(path_.data(), static_cast<Eigen::Index>(path_.size()) / F,
                                          F);
}

std::vector<uint8_t> GymEnv::render(int width, int* height) const {
  if (width < 16 || width > 8192) throw core::Error("", "width", "expected 16..8192 pixels");
  const core::Demo& d = demo();
  const core::Box world = suite_->picture_world();
  const double aspect = (world.y1 - world.y0) / (world.x1 - world.x0);
  *height = std::max(16, static_cast<int>(std::lround(width * aspect)));
  core::Canvas canvas(width, *height, world);
  canvas.clear();
  suite_->draw(canvas, *env_, d, path(),
               suite_->name() + ", demo " + std::to_string(demo_) + ", step " +
                   std::to_string(env_->steps()));
  return canvas.rgb();
}

GymVecEnv::GymVecEnv(std::shared_ptr<const envs::TaskSuite> suite,
                     std::shared_ptr<const core::DemoSet> demos, int num_envs, uint64_t seed,
                     int threads)
    : pool_(std::max(1, std::min(threads, num_envs))) {
  if (num_envs < 1) throw core::Error("", "num_envs", "must be at least 1");
  if (threads < 1) throw core::Error("", "threads", "must be at least 1");
  envs_.reserve(static_cast<size_t>(num_envs));
  for (int i = 0; i < num_envs; ++i)
    envs_.emplace_back(suite, demos, seed + static_cast<uint64_t>(i));
  ended_.assign(static_cast<size_t>(num_envs), 0);
}

void GymVecEnv::reset(std::optional<uint64_t> seed, const ResetOptions& options,
                      const std::vector<int>& places, float* observations) {
  if (!places.empty() && places.size() != envs_.size())
    throw core::Error("", "options.demo",
                      std::to_string(places.size()) + " demo places for " +
                          std::to_string(envs_.size()) + " envs: give one per env");
  std::vector<ResetOptions> own(envs_.size(), options);
  for (size_t i = 0; i < envs_.size(); ++i) {  // every env's options, before any env moves
    own[i].demo = places.empty() ? -1 : places[i];
    try {
      envs_[i].check(own[i]);
    } catch (const core::Error& e) {
      throw core::Error("", "reset", "env " + std::to_string(i) + ": " + e.what());
    }
  }
  const int S = spec().observation_dim;
  started_ = false;
  std::vector<std::string> errors(envs_.size());
  pool_.parallel_for(size(), [&](int i) {
    const auto k = static_cast<size_t>(i);
    try {
      const Eigen::VectorXf o = envs_[k].reset(
          seed ? std::optional<uint64_t>(*seed + static_cast<uint64_t>(i)) : std::nullopt, own[k]);
      std::copy(o.data(), o.data() + S, observations + static_cast<ptrdiff_t>(i) * S);
    } catch (const std::exception& e) {
      errors[k] = e.what();
    }
  });
  fail_on(errors, "reset");
  std::fill(ended_.begin(), ended_.end(), 0);
  auto_reset_ = options;
  auto_reset_.demo = -1;
  started_ = true;
}

void GymVecEnv::fail_on(const std::vector<std::string>& errors, const char* what) {
  for (size_t i = 0; i < errors.size(); ++i)
    if (!errors[i].empty()) {
      for (GymEnv& env : envs_) env.forget();
      started_ = false;
      throw core::Error(
          "", what,
          "env " + std::to_string(i) + ": " + errors[i] + " (every env needs reset() now)");
    }
}

void GymVecEnv::step(const float* actions, float* observations, double* rewards,
                     uint8_t* terminated, uint8_t* truncated, uint8_t* reset) {
  const int S = spec().observation_dim, A = spec().action_dim;
  if (!started_) throw core::Error("", "step", "call reset() first");
  for (int i = 0; i < size(); ++i)  // every action, before any env moves
    if (!ended_[static_cast<size_t>(i)])
      for (int j = 0; j < A; ++j)
        if (!std::isfinite(actions[static_cast<ptrdiff_t>(i) * A + j]))
          throw core::Error("", "action",
                            "env " + std::to_string(i) + ": non-finite value at " +
                                std::to_string(j) + " (no env stepped)");
  std::vector<std::string> errors(envs_.size());
  pool_.parallel_for(size(), [&](int i) {
    const auto k = static_cast<size_t>(i);
    try {
      GymEnv& env = envs_[k];
      float* obs = observations + static_cast<ptrdiff_t>(i) * S;
      if (ended_[k]) {
        const Eigen::VectorXf o = env.reset(std::nullopt, auto_reset_);
        std::copy(o.data(), o.data() + S, obs);
        rewards[i] = 0;
        terminated[i] = truncated[i] = 0;
        reset[i] = 1;
        ended_[k] = 0;
        return;
      }
      const Eigen::Map<const Eigen::VectorXf> a(actions + static_cast<ptrdiff_t>(i) * A, A);
      const envs::StepResult r = env.step(a);
      std::copy(r.observation.data(), r.observation.data() + S, obs);
      rewards[i] = r.reward;
      terminated[i] = r.terminated ? 1 : 0;
      truncated[i] = r.truncated ? 1 : 0;
      reset[i] = 0;
      ended_[k] = r.terminated || r.truncated ? 1 : 0;
    } catch (const std::exception& e) {
      errors[k] = e.what();
    }
  });
  fail_on(errors, "step");
}

}  // namespace itorl::python
