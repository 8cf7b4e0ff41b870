// c10d's Gloo process group is compiled into Debian's libtorch; its header needs the macro.
#define USE_C10D_GLOO 1
#include "algos/process_group.h"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <chrono>
#include <cstdlib>

#include "core/error.h"

namespace itorl::algos {

namespace {

std::optional<long> env_integer(const char* name, long low, long high) {
  const char* v = std::getenv(name);
  if (!v || !*v) return std::nullopt;
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  if (*end != '\0' || x < low || x > high)
    throw core::Error("", name,
                      std::string("is '") + v + "', expected an integer in [" +
                          std::to_string(low) + ", " + std::to_string(high) + "]");
  return x;
}

}  // namespace

std::optional<ProcessGroupSpec> ProcessGroupSpec::from_environment() {
  const auto world = env_integer("WORLD_SIZE", 1, 65536);
  if (!world) return std::nullopt;
  ProcessGroupSpec s;
  s.world_size = static_cast<int>(*world);
  const auto rank = env_integer("RANK", 0, s.world_size - 1);
  if (!rank) throw core::Error("", "RANK", "must be set with WORLD_SIZE (0 .. WORLD_SIZE-1)");
  s.rank = static_cast<int>(*rank);
  s.local_rank = static_cast<int>(env_integer("LOCAL_RANK", 0, 65535).value_or(0));
  if (const char* a = std::getenv("MASTER_ADDR"); a && *a) s.master_addr = a;
  s.master_port = static_cast<int>(env_integer("MASTER_PORT", 1, 65535).value_or(29500));
  s.store_hosted = env_integer("ITORL_STORE_HOSTED", 0, 1).value_or(0) == 1;
  if (const char* t = std::getenv("ITORL_RANK_TIMEOUT"); t && *t) {
    char* end = nullptr;
    s.timeout_seconds = std::strtod(t, &end);
    if (*end != '\0' || !(s.timeout_seconds > 0))
      throw core::Error("", "ITORL_RANK_TIMEOUT",
                        std::string("is '") + t + "', expected seconds > 0");
  }
  return s;
}

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

ProcessGroup::ProcessGroup(const ProcessGroupSpec& spec) : spec_(spec), impl_(new Impl) {
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(spec.timeout_seconds * 1000));
  const std::string where = spec.master_addr + ":" + std::to_string(spec.master_port);
  try {
    c10d::TCPStoreOptions o;
    o.port = static_cast<std::uint16_t>(spec.master_port);
    o.isServer = spec.rank == 0 && !spec.store_hosted;
    o.numWorkers = static_cast<std::size_t>(spec.world_size);
    o.waitWorkers = false;
    o.timeout = timeout;
    impl_->store = c10::make_intrusive<c10d::TCPStore>(spec.master_addr, o);
    auto options = c10d::ProcessGroupGloo::Options::create(timeout);
    // The device for loopback or for this host's name, as torch.distributed picks it.
    const bool loopback = spec.master_addr == "127.0.0.1" || spec.master_addr == "localhost";
    options->devices.push_back(loopback
                                   ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                   : c10d::ProcessGroupGloo::createDefaultDevice());
    options->threads = 1;
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, spec.rank,
                                                               spec.world_size, options);
  } catch (const std::exception& e) {
    throw core::Error("", "ranks",
                      "rank " + std::to_string(spec.rank) + " of " +
                          std::to_string(spec.world_size) + " could not join the group at " +
                          where + ": " + e.what());
  }
}

ProcessGroup::~ProcessGroup() = default;

template <class F>
void ProcessGroup::collective(const char* what, const F& f) {
  try {
    f();
  } catch (const std::exception& e) {
    std::string message = e.what();
    if (const auto nl = message.find('\n'); nl != std::string::npos) message.resize(nl);
    throw core::Error("", "ranks",
                      std::string(what) + " failed on rank " + std::to_string(spec_.rank) +
                          " (a peer rank stopped or is unreachable): " + message);
  }
}

void ProcessGroup::all_reduce_sum(const torch::Tensor& t) {
  if (size() == 1) return;
  collective("all-reduce", [&] {
    std::vector<at::Tensor> v{t};
    impl_->group->allreduce(v)->wait();
  });
}

void ProcessGroup::broadcast(const torch::Tensor& t, int root) {
  if (size() == 1) return;
  collective("broadcast", [&] {
    std::vector<at::Tensor> v{t};
    c10d::BroadcastOptions o;
    o.rootRank = root;
    impl_->group->broadcast(v, o)->wait();
  });
}

void ProcessGroup::broadcast(const std::vector<torch::Tensor>& tensors, int root) {
  if (size() == 1 || tensors.empty()) return;
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> flat;
  for (const auto& t : tensors) flat.push_back(t.reshape({-1}).to(torch::kFloat64));
  const torch::Tensor buffer = torch::cat(flat);
  broadcast(buffer, root);
  int64_t offset = 0;
  for (const auto& t : tensors) {
    t.copy_(buffer.narrow(0, offset, t.numel()).view(t.sizes()));
    offset += t.numel();
  }
}

void ProcessGroup::barrier() {
  if (size() == 1) return;
  collective("barrier", [&] { impl_->group->barrier()->wait(); });
}

struct StoreHost::Impl {
  c10::intrusive_ptr<c10d::TCPStore> store;
};

StoreHost::StoreHost(int world_size, double timeout_seconds) : impl_(new Impl) {
  c10d::TCPStoreOptions o;
  o.port = 0;  // a free port, chosen by the system
  o.isServer = true;
  o.numWorkers = static_cast<std::size_t>(world_size);
  o.waitWorkers = false;
  o.timeout = std::chrono::milliseconds(static_cast<int64_t>(timeout_seconds * 1000));
  try {
    impl_->store = c10::make_intrusive<c10d::TCPStore>("127.0.0.1", o);
  } catch (const std::exception& e) {
    throw core::Error("", "ranks",
                      std::string("cannot serve the ranks' store on loopback: ") + e.what());
  }
}

StoreHost::~StoreHost() = default;

int StoreHost::port() const { return impl_->store->getPort(); }

}  // namespace itorl::algos
