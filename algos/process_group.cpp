// c10d's Gloo process group is compiled into Debian's libtorch; its header needs the macro.
#define USE_C10D_GLOO 1
#include "algos/process_group.h"

#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <map>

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
  // torchrun's agent, at its default (static) rendezvous, hosts the store itself at
  // MASTER_ADDR:MASTER_PORT; its workers' keys go under /worker/attempt_<restart count>, as
  // torch.distributed's do (torch/distributed/rendezvous.py).
  if (const char* agent = std::getenv("TORCHELASTIC_USE_AGENT_STORE");
      agent && std::string(agent) == "True") {
    s.store_hosted = true;
    s.store_prefix =
        "/worker/attempt_" +
        std::to_string(env_integer("TORCHELASTIC_RESTART_COUNT", 0, 1 << 30).value_or(0));
  }
  if (const char* t = std::getenv("ITORL_RANK_TIMEOUT"); t && *t) {
    char* end = nullptr;
    s.timeout_seconds = std::strtod(t, &end);
    if (*end != '\0' || !(s.timeout_seconds > 0))
      throw core::Error("", "ITORL_RANK_TIMEOUT",
                        std::string("is '") + t + "', expected seconds > 0");
  }
  return s;
}

// A shared-memory segment for sums of one size among the ranks of one host: a header of one
// arrival counter per rank (each on its own cache line), then two sets (alternate calls) of one
// slot of n floats per rank. Call k writes set k % 2: a rank that arrives at call k has finished
// reading the set of call k - 2 (it returned from call k - 1, which waited for everyone's
// arrival), so one wait per call suffices.
class SharedSum {
 public:
  SharedSum(int rank, int world, int64_t n, void* base, size_t bytes, bool check_pids)
      : rank_(rank), world_(world), n_(n), base_(base), bytes_(bytes), check_pids_(check_pids) {
    pid(rank_).store(static_cast<int32_t>(getpid()), std::memory_order_release);
  }
  ~SharedSum() { munmap(base_, bytes_); }
  SharedSum(const SharedSum&) = delete;
  SharedSum& operator=(const SharedSum&) = delete;

  static size_t header_bytes(int world) { return static_cast<size_t>(world) * kLine; }
  static size_t bytes_for(int world, int64_t n) {
    return header_bytes(world) + 2 * static_cast<size_t>(world) * slot_bytes(n);
  }

  void sum(float* t, double timeout_seconds) {
    ++calls_;
    const int set = static_cast<int>(calls_ % 2);
    std::memcpy(slot(set, rank_), t, static_cast<size_t>(n_) * sizeof(float));
    counter(rank_).store(calls_, std::memory_order_release);
    const auto start = std::chrono::steady_clock::now();
    for (int r = 0; r < world_; ++r) {
      for (uint64_t spins = 0; counter(r).load(std::memory_order_acquire) < calls_; ++spins) {
        // Spin briefly, then yield, then sleep: a rank that waits long (for a peer's checkpoint,
        // say) leaves its core to the others.
        if (spins < 2000) continue;
        if (spins < 20000) {
          sched_yield();
        } else {
          const timespec pause{0, 50000};  // 50 µs
          nanosleep(&pause, nullptr);
        }
        if (spins % 1024 != 0) continue;
        // A peer that died never arrives: its process is gone (one host, one pid space).
        const int32_t peer = pid(r).load(std::memory_order_acquire);
        if (check_pids_ && peer > 0 && kill(peer, 0) != 0 && errno == ESRCH)
          throw std::runtime_error("rank " + std::to_string(r) + " (process " +
                                   std::to_string(peer) + ") has stopped");
        if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >
            timeout_seconds)
          throw std::runtime_error("rank " + std::to_string(r) + " did not arrive within " +
                                   std::to_string(timeout_seconds) + " s");
      }
    }
    const float* first = slot(set, 0);
    std::memcpy(t, first, static_cast<size_t>(n_) * sizeof(float));
    for (int r = 1; r < world_; ++r) {
      const float* other = slot(set, r);
      for (int64_t i = 0; i < n_; ++i) t[i] += other[i];
    }
  }

 private:
  static constexpr size_t kLine = 64;
  static size_t slot_bytes(int64_t n) {
    return (static_cast<size_t>(n) * sizeof(float) + kLine - 1) / kLine * kLine;
  }
  // Rank r's line: its arrival counter, then its process id.
  std::atomic<uint64_t>& counter(int r) {
    return *reinterpret_cast<std::atomic<uint64_t>*>(static_cast<char*>(base_) +
                                                     static_cast<size_t>(r) * kLine);
  }
  std::atomic<int32_t>& pid(int r) {
    return *reinterpret_cast<std::atomic<int32_t>*>(static_cast<char*>(base_) +
                                                    static_cast<size_t>(r) * kLine + 8);
  }
  float* slot(int set, int r) {
    return reinterpret_cast<float*>(static_cast<char*>(base_) + header_bytes(world_) +
                                    (static_cast<size_t>(set) * world_ + r) * slot_bytes(n_));
  }
  int rank_, world_;
  int64_t n_;
  void* base_;
  size_t bytes_;
  bool check_pids_;
  uint64_t calls_ = 0;
};

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
  bool one_host = false;    // every rank on this host, and ITORL_SHM not 0 on any
  bool check_pids = false;  // every rank in one pid namespace: a dead peer's pid is gone
  std::map<int64_t, std::unique_ptr<SharedSum>> sums;  // by size; null: Gloo for that size
  int64_t shared_reduces = 0;
};

namespace {

std::string host_name() {
  char name[256] = {};
  gethostname(name, sizeof name - 1);
  return name;
}

// The id of this process's namespace of a kind ("pid", "ipc"), or "" if it cannot be read.
std::string namespace_of(const char* kind) {
  char link[128] = {};
  const std::string path = std::string("/proc/self/ns/") + kind;
  const ssize_t n = readlink(path.c_str(), link, sizeof link - 1);
  return n > 0 ? std::string(link, static_cast<size_t>(n)) : std::string();
}

}  // namespace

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
    const auto tcp = c10::make_intrusive<c10d::TCPStore>(spec.master_addr, o);
    if (spec.store_prefix.empty())
      impl_->store = tcp;
    else
      impl_->store = c10::make_intrusive<c10d::PrefixStore>(spec.store_prefix, tcp);
    auto options = c10d::ProcessGroupGloo::Options::create(timeout);
    // The network device as torch.distributed picks it: GLOO_SOCKET_IFNAME's interfaces (a
    // comma-separated list) when given, loopback for a master on loopback, else the address
    // this host's name resolves to.
    const bool loopback = spec.master_addr == "127.0.0.1" || spec.master_addr == "localhost";
    const char* interfaces = std::getenv("GLOO_SOCKET_IFNAME");
    if (interfaces && *interfaces) {
      const std::string list = interfaces;
      for (size_t begin = 0; begin <= list.size();) {
        const size_t comma = std::min(list.find(',', begin), list.size());
        if (comma > begin)
          options->devices.push_back(
              c10d::ProcessGroupGloo::createDeviceForInterface(list.substr(begin, comma - begin)));
        begin = comma + 1;
      }
    } else {
      options->devices.push_back(loopback
                                     ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                     : c10d::ProcessGroupGloo::createDefaultDevice());
    }
    options->threads = 1;
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, spec.rank,
                                                               spec.world_size, options);
    // Shared memory for the sums when every rank is on this host and wants it (ITORL_SHM not
    // 0 on any of them); dead peers are found by pid when they share a pid namespace. Every
    // rank reads every rank's record, so all decide alike.
    const char* shm = std::getenv("ITORL_SHM");
    const std::string record = host_name() + "|" + (shm && std::string(shm) == "0" ? "0" : "1") +
                               "|" + namespace_of("pid");
    impl_->store->set("itorl/host/" + std::to_string(spec.rank),
                      std::vector<uint8_t>(record.begin(), record.end()));
    bool same_host = true, wanted = true, same_pids = true;
    for (int r = 0; r < spec.world_size; ++r) {
      const std::vector<uint8_t> v = impl_->store->get("itorl/host/" + std::to_string(r));
      const std::string other(v.begin(), v.end());
      const size_t a = other.find('|'), b = other.rfind('|');
      same_host = same_host && other.substr(0, a) == record.substr(0, record.find('|'));
      wanted = wanted && a != std::string::npos && other.substr(a + 1, 1) == "1";
      same_pids = same_pids && other.substr(b + 1) == record.substr(record.rfind('|') + 1);
    }
    impl_->one_host = same_host && wanted;
    impl_->check_pids = same_pids;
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

// Collective, at a size's first sum: rank 0 makes a segment (its pages allocated now, so that a
// full /dev/shm is an error here and not a SIGBUS later) and names it in the store; every rank
// maps it and says in the store whether it could; rank 0 unlinks the name once all have said,
// so nothing is left behind. If any rank could not (no space, another IPC namespace), every
// rank gets null: the sums of this size go through Gloo.
std::unique_ptr<SharedSum> ProcessGroup::make_shared_sum(int64_t n) {
  const std::string key = "itorl/shm/" + std::to_string(n);
  const size_t bytes = SharedSum::bytes_for(size(), n);
  std::string name;
  int fd = -1;
  if (rank() == 0) {
    name = "/itorl-" + std::to_string(getpid()) + "-" + std::to_string(n);
    fd = shm_open(name.c_str(), O_CREAT | O_EXCL | O_RDWR, 0600);
    if (fd >= 0 && posix_fallocate(fd, 0, static_cast<off_t>(bytes)) != 0) {
      close(fd);
      shm_unlink(name.c_str());
      fd = -1;
    }
    const std::string published = fd >= 0 ? name : std::string();  // "": no segment
    impl_->store->set(key, std::vector<uint8_t>(published.begin(), published.end()));
  } else {
    const std::vector<uint8_t> v = impl_->store->get(key);
    name.assign(v.begin(), v.end());
    if (!name.empty()) fd = shm_open(name.c_str(), O_RDWR, 0600);
  }
  void* base = MAP_FAILED;
  if (fd >= 0) {
    base = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    close(fd);
  }
  std::unique_ptr<SharedSum> shared;
  if (base != MAP_FAILED)
    shared = std::make_unique<SharedSum>(rank(), size(), n, base, bytes, impl_->check_pids);
  const std::string ok = shared ? "1" : "0";
  impl_->store->set(key + "/ok/" + std::to_string(rank()),
                    std::vector<uint8_t>(ok.begin(), ok.end()));
  bool all = true;
  for (int r = 0; r < size(); ++r) {
    const std::vector<uint8_t> v = impl_->store->get(key + "/ok/" + std::to_string(r));
    all = all && v.size() == 1 && v[0] == '1';
  }
  if (rank() == 0 && !name.empty()) shm_unlink(name.c_str());
  if (!all) shared.reset();
  return shared;
}

void ProcessGroup::all_reduce_sum(const torch::Tensor& t) {
  if (size() == 1) return;
  if (impl_->one_host && t.scalar_type() == torch::kFloat && t.is_contiguous() && t.numel() > 0) {
    bool shared_used = false;
    collective("all-reduce", [&] {
      auto [it, first] = impl_->sums.try_emplace(t.numel());
      if (first) it->second = make_shared_sum(t.numel());  // null: Gloo for this size
      if (!it->second) return;
      it->second->sum(t.data_ptr<float>(), spec_.timeout_seconds);
      shared_used = true;
    });
    if (shared_used) {
      ++impl_->shared_reduces;
      return;
    }
  }
  collective("all-reduce", [&] {
    std::vector<at::Tensor> v{t};
    impl_->group->allreduce(v)->wait();
  });
}

int64_t ProcessGroup::shared_memory_reduces() const { return impl_->shared_reduces; }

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
