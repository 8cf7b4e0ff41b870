#include "models/demo_batch.h"

#include "core/error.h"

namespace itorl::models {

namespace {

torch::Tensor from_matrix(const core::MatrixRF& m, int64_t rows) {
  return torch::from_blob(const_cast<float*>(m.data()), {rows, m.cols()}, torch::kFloat32).clone();
}

void finish_slots(DemoBatch& b) {
  const int64_t B = b.index.size(0), D = b.states.size(0);
  auto idx = b.index.accessor<int64_t, 1>();
  std::vector<int64_t> count(static_cast<size_t>(D), 0), slots(static_cast<size_t>(B));
  bool sorted = true;
  for (int64_t i = 0; i < B; ++i) {
    if (i > 0 && idx[i] < idx[i - 1]) sorted = false;
    slots[static_cast<size_t>(i)] = count[static_cast<size_t>(idx[i])]++;
  }
  int64_t n = 0;
  bool equal = true;
  for (int64_t c : count) {
    n = std::max(n, c);
    equal = equal && c == count[0];
  }
  for (int64_t i = 0; i < B; ++i) slots[static_cast<size_t>(i)] += idx[i] * n;
  b.group_size = n;
  b.contiguous = sorted && equal && n * D == B;
  b.slots = torch::tensor(slots, torch::kLong);
}

}  // namespace

DemoBatch make_demo_batch(const std::vector<const core::Demo*>& demos,
                          const std::vector<int64_t>& sample_demo) {
  if (demos.empty()) throw core::Error("", "DemoBatch", "needs at least one demo");
  const int64_t D = static_cast<int64_t>(demos.size());
  int64_t T = 0;
  for (const auto* d : demos) T = std::max<int64_t>(T, d->length());
  const int64_t S = demos[0]->observations.cols(), A = demos[0]->actions.cols();
  const int64_t W = static_cast<int64_t>(demos[0]->task.task_param.size());
  const int64_t F = demos[0]->features.cols();
  DemoBatch b;
  b.states = torch::zeros({D, T, S});
  b.actions = torch::zeros({D, T, A});
  b.padding = torch::ones({D, T}, torch::kBool);
  b.task_param = torch::zeros({D, W});
  b.features = torch::zeros({D, T, F});
  for (int64_t i = 0; i < D; ++i) {
    const core::Demo& d = *demos[static_cast<size_t>(i)];
    const int64_t t = d.length();
    // Checked here too (a demo is read as raw rows): every demo as wide as demo 0, with a state
    // for each action.
    if (d.observations.cols() != S || d.actions.cols() != A || d.observations.rows() < t ||
        static_cast<int64_t>(d.task.task_param.size()) != W)
      throw core::Error(
          "", "DemoBatch",
          "demo " + std::to_string(i) + " has " + std::to_string(d.observations.rows()) + " x " +
              std::to_string(d.observations.cols()) + " observations, " + std::to_string(t) +
              " x " + std::to_string(d.actions.cols()) + " actions and " +
              std::to_string(d.task.task_param.size()) + " task parameters; expected at least " +
              std::to_string(t) + " x " + std::to_string(S) + ", " + std::to_string(t) + " x " +
              std::to_string(A) + " and " + std::to_string(W) + " (as demo 0's)");
    b.states[i].narrow(0, 0, t).copy_(from_matrix(d.observations, t));  // s_0..s_{T-1}
    b.actions[i].narrow(0, 0, t).copy_(from_matrix(d.actions, t));
    if (d.features.cols() != F || (F > 0 && d.features.rows() < t))
      throw core::Error("", "DemoBatch",
                        "demo " + std::to_string(i) + " has features of " +
                            std::to_string(d.features.rows()) + " x " +
                            std::to_string(d.features.cols()) + ", expected at least " +
                            std::to_string(t) + " x " + std::to_string(F) + " (as demo 0's)");
    if (F > 0) b.features[i].narrow(0, 0, t).copy_(from_matrix(d.features, t));
    b.padding[i].narrow(0, 0, t).fill_(false);
    b.task_param[i].copy_(
        torch::from_blob(const_cast<float*>(d.task.task_param.data()), {W}, torch::kFloat32));
  }
  for (int64_t s : sample_demo)
    if (s < 0 || s >= D) throw core::Error("", "DemoBatch", "sample demo index out of range");
  b.index = torch::tensor(sample_demo, torch::kLong);
  finish_slots(b);
  return b;
}

torch::Tensor DemoBatch::group(const torch::Tensor& x) const {
  auto shape = x.sizes().vec();
  shape.erase(shape.begin());
  std::vector<int64_t> grouped{demos(), group_size};
  grouped.insert(grouped.end(), shape.begin(), shape.end());
  if (contiguous) return x.reshape(grouped);
  std::vector<int64_t> flat{demos() * group_size};
  flat.insert(flat.end(), shape.begin(), shape.end());
  return torch::zeros(flat, x.options()).index_copy(0, slots, x).reshape(grouped);
}

torch::Tensor DemoBatch::ungroup(const torch::Tensor& x) const {
  std::vector<int64_t> flat{x.size(0) * x.size(1)};
  for (int64_t i = 2; i < x.dim(); ++i) flat.push_back(x.size(i));
  if (contiguous) return x.reshape(flat);
  return x.reshape(flat).index_select(0, slots);
}

DemoBatch DemoBatch::over_demo_states() const {
  DemoBatch b = *this;
  const int64_t D = demos(), T = states.size(1);
  b.index = torch::arange(D).repeat_interleave(T);
  b.slots = torch::arange(D * T);
  b.group_size = T;
  b.contiguous = true;
  return b;
}

DemoBatch DemoBatch::with_index(const torch::Tensor& sample_demo) const {
  DemoBatch b = *this;
  b.index = sample_demo.to(torch::kLong).contiguous();
  if (b.index.numel() > 0 &&
      (b.index.min().item<int64_t>() < 0 || b.index.max().item<int64_t>() >= demos()))
    throw core::Error("", "DemoBatch", "sample demo index out of range");
  finish_slots(b);
  return b;
}

DemoBatch DemoBatch::with_features() const {
  if (!features.defined() || features.size(0) != demos() || features.size(1) != states.size(1))
    throw core::Error("", "DemoBatch", "no features of its demos' states to join");
  DemoBatch b = *this;
  b.states = torch::cat({states, features}, 2);
  return b;
}

DemoBatch per_sample(const DemoBatch& batch) {
  DemoBatch b;
  b.states = batch.states.index_select(0, batch.index);
  b.actions = batch.actions.index_select(0, batch.index);
  b.padding = batch.padding.index_select(0, batch.index);
  b.task_param = batch.task_param.index_select(0, batch.index);
  if (batch.features.defined()) b.features = batch.features.index_select(0, batch.index);
  b.index = torch::arange(batch.samples());
  b.slots = b.index.clone();
  b.group_size = 1;
  b.contiguous = true;
  return b;
}

}  // namespace itorl::models
