#include "algos/replay.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/failpoint.h"

namespace itorl::algos {

ReplayBuffer::ReplayBuffer(const std::vector<const core::Demo*>& demos,
                           const ReplayOptions& options, const ImitatorReward& reward,
                           bool store_features)
    : demos_(demos), options_(options) {
  if (demos.empty()) throw core::Error("", "replay", "no training demos");
  if (options.demos_per_batch < 1) throw core::Error("", "replay.demos_per_batch", "must be >= 1");
  if (!(options.demo_fraction >= 0 && options.demo_fraction < 1))
    throw core::Error("", "replay.demo_fraction", "must be in [0, 1)");
  S_ = demos[0]->observations.cols();
  A_ = demos[0]->actions.cols();
  if (store_features) {
    F_ = demos[0]->features.cols();
    if (F_ < 1)
      throw core::Error("", "critic.privileged",
                        "the demos carry no reward features for a privileged critic to see");
    for (size_t i = 0; i < demos.size(); ++i)
      if (demos[i]->features.cols() != F_ || demos[i]->features.rows() != demos[i]->length() + 1)
        throw core::Error("", "replay",
                          "training demo " + std::to_string(i) + " has features of " +
                              std::to_string(demos[i]->features.rows()) + " x " +
                              std::to_string(demos[i]->features.cols()) + ", expected " +
                              std::to_string(demos[i]->length() + 1) + " x " + std::to_string(F_));
  }
  if (options.per_demo < 0)
    throw core::Error("", "replay.per_demo", "must be >= 0 (0: replay.size split over the demos)");
  capacity_ = options.per_demo > 0
                  ? options.per_demo
                  : std::max<int64_t>(options.min_per_demo,
                                      options.size / static_cast<int64_t>(demos.size()));
  buffers_.resize(demos.size());
  for (const core::Demo* d : demos) {
    const int64_t T = d->length();
    Expert e;
    e.observations = torch::from_blob(const_cast<float*>(d->observations.data()), {T, S_}).clone();
    e.next_observations =
        torch::from_blob(const_cast<float*>(d->observations.data()) + S_, {T, S_}).clone();
    e.actions = torch::from_blob(const_cast<float*>(d->actions.data()), {T, A_}).clone();
    if (F_ > 0) {
      float* f = const_cast<float*>(d->features.data());
      e.features = torch::from_blob(f, {T, F_}).clone();
      e.next_features = torch::from_blob(f + F_, {T, F_}).clone();
    }
    std::vector<float> r(static_cast<size_t>(T)), term(static_cast<size_t>(T));
    for (int64_t t = 0; t < T; ++t) {
      r[static_cast<size_t>(t)] =
          static_cast<float>(reward(*d, d->features.row(t).data(), d->actions.row(t).data(),
                                    d->rewards[static_cast<size_t>(t)], t + 1 == T));
      term[static_cast<size_t>(t)] = d->terminations[static_cast<size_t>(t)] ? 1.0f : 0.0f;
    }
    e.rewards = torch::tensor(r);
    e.terminated = torch::tensor(term);
    expert_.push_back(e);
  }
}

void ReplayBuffer::add(int demo, const float* observation, const float* action, float reward,
                       const float* next_observation, bool terminated, const float* features,
                       const float* next_features) {
  Ring& ring = buffers_.at(static_cast<size_t>(demo));
  if (F_ > 0 && (features == nullptr || next_features == nullptr))
    throw core::Error("", "replay", "add() without the features this buffer stores");
  const auto rows = static_cast<int64_t>(ring.rewards.size());
  if (ring.next >= rows)  // filling for the first time: room for twice as many (at most all)
    ring.reserve_rows(std::min(capacity_, std::max<int64_t>(1024, 2 * rows)), S_, A_, F_);
  const auto i = static_cast<size_t>(ring.next);
  if (F_ > 0) {
    std::copy(features, features + F_, ring.features.begin() + static_cast<std::ptrdiff_t>(i * F_));
    std::copy(next_features, next_features + F_,
              ring.next_features.begin() + static_cast<std::ptrdiff_t>(i * F_));
  }
  std::copy(observation, observation + S_,
            ring.observations.begin() + static_cast<std::ptrdiff_t>(i * S_));
  std::copy(next_observation, next_observation + S_,
            ring.next_observations.begin() + static_cast<std::ptrdiff_t>(i * S_));
  std::copy(action, action + A_, ring.actions.begin() + static_cast<std::ptrdiff_t>(i * A_));
  ring.rewards[i] = reward;
  ring.terminated[i] = terminated ? 1.0f : 0.0f;
  ring.next = (ring.next + 1) % capacity_;
  ring.count = std::min(ring.count + 1, capacity_);
}

void ReplayBuffer::Ring::reserve_rows(int64_t n, int64_t S, int64_t A, int64_t F) {
  features.resize(static_cast<size_t>(n * F));
  next_features.resize(static_cast<size_t>(n * F));
  observations.resize(static_cast<size_t>(n * S));
  next_observations.resize(static_cast<size_t>(n * S));
  actions.resize(static_cast<size_t>(n * A));
  rewards.resize(static_cast<size_t>(n));
  terminated.resize(static_cast<size_t>(n));
}

int64_t ReplayBuffer::size() const {
  int64_t n = 0;
  for (const auto& r : buffers_) n += r.count;
  return n;
}

Batch ReplayBuffer::sample(int batch_size, core::Rng& rng, bool expert_only,
                           int demos_wanted) const {
  std::vector<int> ready;
  for (size_t i = 0; i < buffers_.size(); ++i)
    if (buffers_[i].count > 0 || expert_only) ready.push_back(static_cast<int>(i));
  if (ready.empty()) throw core::Error("", "replay", "sample() before any transition was stored");
  rng.shuffle(ready);
  const int K = std::min<int>(demos_wanted > 0 ? demos_wanted : options_.demos_per_batch,
                              static_cast<int>(ready.size()));
  ready.resize(static_cast<size_t>(K));
  std::sort(ready.begin(), ready.end());
  const int64_t n = std::max(1, batch_size / K);
  const int64_t n_expert =
      expert_only
          ? n
          : static_cast<int64_t>(std::ceil(options_.demo_fraction * static_cast<double>(n)));
  const int64_t n_own = n - n_expert, B = n * K;

  Batch b;
  b.observations = torch::empty({B, S_});
  b.next_observations = torch::empty({B, S_});
  b.actions = torch::empty({B, A_});
  b.rewards = torch::empty({B});
  b.terminated = torch::empty({B});
  float *obs = b.observations.data_ptr<float>(), *next = b.next_observations.data_ptr<float>(),
        *act = b.actions.data_ptr<float>(), *rew = b.rewards.data_ptr<float>(),
        *term = b.terminated.data_ptr<float>();
  float *feat = nullptr, *next_feat = nullptr;
  if (F_ > 0) {
    b.features = torch::empty({B, F_});
    b.next_features = torch::empty({B, F_});
    feat = b.features.data_ptr<float>();
    next_feat = b.next_features.data_ptr<float>();
  }
  std::vector<const core::Demo*> demos;
  std::vector<int64_t> sample_demo;
  for (int k = 0; k < K; ++k) {
    const Ring& ring = buffers_[static_cast<size_t>(ready[static_cast<size_t>(k)])];
    const Expert& e = expert_[static_cast<size_t>(ready[static_cast<size_t>(k)])];
    demos.push_back(demos_[static_cast<size_t>(ready[static_cast<size_t>(k)])]);
    const int64_t T = e.rewards.size(0);
    for (int64_t j = 0; j < n; ++j) {
      const int64_t row = k * n + j;
      sample_demo.push_back(k);
      if (j < n_own) {
        const auto i = static_cast<size_t>(rng.below(static_cast<uint64_t>(ring.count)));
        std::copy_n(ring.observations.begin() + static_cast<std::ptrdiff_t>(i * S_), S_,
                    obs + row * S_);
        std::copy_n(ring.next_observations.begin() + static_cast<std::ptrdiff_t>(i * S_), S_,
                    next + row * S_);
        std::copy_n(ring.actions.begin() + static_cast<std::ptrdiff_t>(i * A_), A_, act + row * A_);
        rew[row] = ring.rewards[i];
        term[row] = ring.terminated[i];
        if (F_ > 0) {
          std::copy_n(ring.features.begin() + static_cast<std::ptrdiff_t>(i * F_), F_,
                      feat + row * F_);
          std::copy_n(ring.next_features.begin() + static_cast<std::ptrdiff_t>(i * F_), F_,
                      next_feat + row * F_);
        }
      } else {
        const auto t = static_cast<int64_t>(rng.below(static_cast<uint64_t>(T)));
        std::copy_n(e.observations.data_ptr<float>() + t * S_, S_, obs + row * S_);
        std::copy_n(e.next_observations.data_ptr<float>() + t * S_, S_, next + row * S_);
        std::copy_n(e.actions.data_ptr<float>() + t * A_, A_, act + row * A_);
        rew[row] = e.rewards.data_ptr<float>()[t];
        term[row] = e.terminated.data_ptr<float>()[t];
        if (F_ > 0) {
          std::copy_n(e.features.data_ptr<float>() + t * F_, F_, feat + row * F_);
          std::copy_n(e.next_features.data_ptr<float>() + t * F_, F_, next_feat + row * F_);
        }
      }
    }
  }
  b.demos = models::make_demo_batch(demos, sample_demo);
  if (core::failpoint("replay.nan_reward")) rew[0] = std::numeric_limits<float>::quiet_NaN();
  return b;
}

// A ring fills from row 0 and wraps only once full, so until then it holds rows 0..count-1
// (next == count): only those are written. On 240 maps a run has 1200 rings of 1000 rows with
// a few hundred filled each, and writing whole rings made its checkpoints five times the size
// of what they held. load() takes both this and whole rings (checkpoints written before).
void ReplayBuffer::save(torch::serialize::OutputArchive& archive) const {
  for (size_t i = 0; i < buffers_.size(); ++i) {
    const Ring& r = buffers_[i];
    const std::string p = "replay/" + std::to_string(i) + "/";
    auto rows = [&](const std::vector<float>& v, int64_t width) {
      const int64_t n = r.count * width;
      if (n == 0) return torch::empty({0});
      return torch::from_blob(const_cast<float*>(v.data()), {n}).clone();
    };
    archive.write(p + "observations", rows(r.observations, S_));
    archive.write(p + "next_observations", rows(r.next_observations, S_));
    archive.write(p + "actions", rows(r.actions, A_));
    archive.write(p + "rewards", rows(r.rewards, 1));
    archive.write(p + "terminated", rows(r.terminated, 1));
    if (F_ > 0) {  // written only when stored: checkpoints without features are as before
      archive.write(p + "features", rows(r.features, F_));
      archive.write(p + "next_features", rows(r.next_features, F_));
    }
    archive.write(p + "cursor", torch::tensor({r.next, r.count}, torch::kLong));
  }
}

void ReplayBuffer::load(torch::serialize::InputArchive& archive) {
  for (size_t i = 0; i < buffers_.size(); ++i) {
    Ring& r = buffers_[i];
    const std::string p = "replay/" + std::to_string(i) + "/";
    torch::Tensor cursor;
    archive.read(p + "cursor", cursor);
    if (cursor.numel() != 2 || cursor.scalar_type() != torch::kLong)
      throw core::Error("", p + "cursor", "expected 2 integers (next, count)");
    const int64_t next = cursor[0].item<int64_t>(), count = cursor[1].item<int64_t>();
    // Filled from row 0: next == count until the ring is full, then any row.
    if (count < 0 || count > capacity_ || next < 0 || next >= capacity_ ||
        (count < capacity_ && next != count))
      throw core::Error("", p + "cursor",
                        "next " + std::to_string(next) + ", count " + std::to_string(count) +
                            " do not fit a ring of capacity " + std::to_string(capacity_) +
                            " (0 <= count <= capacity, next = count until full, next < "
                            "capacity): a checkpoint of other replay options, or damaged");
    // The rows stored (this version) or the whole ring (before); nothing for an unused ring.
    auto read = [&](const std::string& key, std::vector<float>& out, int64_t width) {
      torch::Tensor t;
      archive.read(p + key, t);
      const int64_t n = t.numel();
      if (n != count * width && n != capacity_ * width)
        throw core::Error("", p + key,
                          "expected " + std::to_string(count * width) + " values (" +
                              std::to_string(count) + " rows of " + std::to_string(width) +
                              ") or " + std::to_string(capacity_ * width) +
                              " (the whole ring), got " + std::to_string(n));
      if (n == 0) {  // never added to: allocated at the first add, as before
        out.clear();
        return;
      }
      t = t.to(torch::kFloat).contiguous();
      out.assign(t.data_ptr<float>(), t.data_ptr<float>() + n);  // add() grows it from here
    };
    read("observations", r.observations, S_);
    read("next_observations", r.next_observations, S_);
    read("actions", r.actions, A_);
    read("rewards", r.rewards, 1);
    read("terminated", r.terminated, 1);
    if (F_ > 0) {
      torch::Tensor probe;
      if (!archive.try_read(p + "features", probe))
        throw core::Error("", p + "features",
                          "missing: the checkpoint was written without critic.privileged (resume "
                          "with the run's own config)");
      read("features", r.features, F_);
      read("next_features", r.next_features, F_);
    }
    r.next = next;
    r.count = count;
  }
}

}  // namespace itorl::algos
