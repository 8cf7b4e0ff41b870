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
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "core/error.h"
#include "core/metrics.h"

namespace itorl::algos {

namespace {

// Seconds > 0 from the variable `name`, or `fallback` where it is unset.
double env_seconds(const char* name, double fallback) {
  const char* t = std::getenv(name);
  if (!t || !*t) return fallback;
  char* end = nullptr;
  const double seconds = std::strtod(t, &end);
  if (*end != '\0' || !(seconds > 0))
    throw core::Error("", name, std::string("is '") + t + "', expected seconds > 0");
  return seconds;
}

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

// Slurm's srun, one task per rank (WORLD_SIZE unset): SLURM_PROCID, SLURM_STEP_NUM_TASKS (or
// SLURM_NTASKS), SLURM_LOCALID. Read only inside a job step (SLURM_STEP_ID, which srun sets): a
// batch script's own shell has SLURM_NTASKS too, and an `itorl train` run there is one process.
// ITORL_SLURM=0 ignores them (srun's tasks as runs of their own). A step of one task is no group
// (nullopt). MASTER_ADDR: loopback when the step has one node (SLURM_STEP_NUM_NODES 1), else it
// must be set; MASTER_PORT when unset: 20000 + 10 (SLURM_JOB_ID % 1000) + SLURM_STEP_ID % 10, so
// that jobs and steps sharing a node do not meet (and the keys are under the step's prefix).
std::optional<ProcessGroupSpec> from_slurm() {
  if (env_integer("ITORL_SLURM", 0, 1).value_or(1) == 0) return std::nullopt;
  const auto step = env_integer("SLURM_STEP_ID", 0, 1L << 40);
  if (!step) return std::nullopt;
  const char* tasks_name =
      std::getenv("SLURM_STEP_NUM_TASKS") ? "SLURM_STEP_NUM_TASKS" : "SLURM_NTASKS";
  const auto tasks = env_integer(tasks_name, 1, 65536);
  if (!tasks || *tasks == 1) return std::nullopt;
  const auto rank = env_integer("SLURM_PROCID", 0, *tasks - 1);
  if (!rank) return std::nullopt;
  ProcessGroupSpec s;
  s.world_size = static_cast<int>(*tasks);
  s.world_size_from = tasks_name;
  s.rank = static_cast<int>(*rank);
  s.local_rank = static_cast<int>(env_integer("SLURM_LOCALID", 0, 65535).value_or(0));
  auto nodes = env_integer("SLURM_STEP_NUM_NODES", 1, 1 << 20);
  if (!nodes) nodes = env_integer("SLURM_NNODES", 1, 1 << 20);
  if (const char* a = std::getenv("MASTER_ADDR"); a && *a)
    s.master_addr = a;
  else if (nodes.value_or(1) > 1)
    throw core::Error("", "MASTER_ADDR",
                      "is not set, and this Slurm step runs on " + std::to_string(*nodes) +
                          " nodes: export MASTER_ADDR=<the step's first node> before srun (for a "
                          "step over the whole job: $(scontrol show hostnames "
                          "\"$SLURM_JOB_NODELIST\" | head -n 1)), or ITORL_SLURM=0 for tasks "
                          "that are runs of their own");
  const long job = env_integer("SLURM_JOB_ID", 0, 1L << 40).value_or(0);
  s.master_port = static_cast<int>(
      env_integer("MASTER_PORT", 1, 65535).value_or(20000 + 10 * (job % 1000) + *step % 10));
  s.store_prefix = "/slurm/" + std::to_string(job) + "." + std::to_string(*step);
  return s;
}

}  // namespace

std::optional<ProcessGroupSpec> ProcessGroupSpec::from_environment() {
  const auto world = env_integer("WORLD_SIZE", 1, 65536);
  ProcessGroupSpec s;
  if (world) {
    s.world_size = static_cast<int>(*world);
    const auto rank = env_integer("RANK", 0, s.world_size - 1);
    if (!rank) throw core::Error("", "RANK", "must be set with WORLD_SIZE (0 .. WORLD_SIZE-1)");
    s.rank = static_cast<int>(*rank);
    s.local_rank = static_cast<int>(env_integer("LOCAL_RANK", 0, 65535).value_or(0));
    if (const char* a = std::getenv("MASTER_ADDR"); a && *a) s.master_addr = a;
    s.master_port = static_cast<int>(env_integer("MASTER_PORT", 1, 65535).value_or(29500));
  } else if (auto slurm = from_slurm()) {
    s = *slurm;
  } else {
    return std::nullopt;
  }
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
  s.phase_timeout_seconds = env_seconds("ITORL_PHASE_TIMEOUT", s.phase_timeout_seconds);
  s.timeout_seconds = env_seconds("ITORL_RANK_TIMEOUT", s.timeout_seconds);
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

namespace {

// A rank's heartbeat: a counter in the store this rank's own thread raises every kBeat, on a
// connection of its own (the main one may be blocked in a wait). Others read it to tell a peer
// that is slow (it beats) from one that is gone (it does not).
constexpr auto kBeat = std::chrono::milliseconds(500);

std::string beat_key(int rank) { return "itorl/beat/" + std::to_string(rank); }

class Heartbeat {
 public:
  Heartbeat(c10::intrusive_ptr<c10d::Store> store, int rank)
      : store_(std::move(store)), key_(beat_key(rank)), thread_([this] { loop(); }) {}
  ~Heartbeat() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  Heartbeat(const Heartbeat&) = delete;
  Heartbeat& operator=(const Heartbeat&) = delete;

 private:
  void loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!stop_) {
      lock.unlock();
      try {
        store_->add(key_, 1);
      } catch (const std::exception&) {
        return;  // the store is gone (its host stopped): the main thread will find out
      }
      lock.lock();
      wake_.wait_for(lock, kBeat, [&] { return stop_; });
    }
  }
  c10::intrusive_ptr<c10d::Store> store_;
  std::string key_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::thread thread_;  // last: started once the rest is ready
};

}  // namespace

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
  bool one_host = false;    // every rank on this host, and ITORL_SHM not 0 on any
  bool check_pids = false;  // every rank in one pid namespace: a dead peer's pid is gone
  std::map<int64_t, std::unique_ptr<SharedSum>> sums;  // by size; null: Gloo for that size
  int64_t shared_reduces = 0;
  int64_t phases = 0;                    // wait_for_peers calls so far (the same on every rank)
  std::unique_ptr<Heartbeat> heartbeat;  // last: stopped first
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

// A connection to the group's store (rank 0 serves it unless a launcher does), under the
// spec's prefix.
c10::intrusive_ptr<c10d::Store> connect_store(const ProcessGroupSpec& spec, bool serve,
                                              std::chrono::milliseconds timeout) {
  c10d::TCPStoreOptions o;
  o.port = static_cast<std::uint16_t>(spec.master_port);
  o.isServer = serve;
  o.numWorkers = static_cast<std::size_t>(spec.world_size);
  o.waitWorkers = false;
  o.timeout = timeout;
  const auto tcp = c10::make_intrusive<c10d::TCPStore>(spec.master_addr, o);
  if (spec.store_prefix.empty()) return tcp;
  return c10::make_intrusive<c10d::PrefixStore>(spec.store_prefix, tcp);
}

std::string first_line(const std::string& message) { return message.substr(0, message.find('\n')); }

std::string text_of(const std::vector<uint8_t>& v) { return std::string(v.begin(), v.end()); }
std::vector<uint8_t> bytes_of(const std::string& s) {
  return std::vector<uint8_t>(s.begin(), s.end());
}

}  // namespace

ProcessGroup::ProcessGroup(const ProcessGroupSpec& spec) : spec_(spec), impl_(new Impl) {
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(spec.timeout_seconds * 1000));
  const std::string where = spec.master_addr + ":" + std::to_string(spec.master_port);
  try {
    impl_->store = connect_store(spec, spec.rank == 0 && !spec.store_hosted, timeout);
    // Every rank's record before Gloo's mesh (which would only time out on a mismatch): its
    // WORLD_SIZE, host, whether it wants shared memory (ITORL_SHM not 0) and pid namespace.
    // Rank 0's is read first, so a rank told another WORLD_SIZE says so at once.
    const char* shm = std::getenv("ITORL_SHM");
    const std::string record = std::to_string(spec.world_size) + "," + host_name() + "," +
                               (shm && std::string(shm) == "0" ? "0" : "1") + "," +
                               namespace_of("pid");
    impl_->store->set("itorl/host/" + std::to_string(spec.rank), bytes_of(record));
    const auto mine = core::split_csv(record);
    bool same_host = true, wanted = true, same_pids = true;
    for (int r = 0; r < spec.world_size; ++r) {
      const auto other =
          core::split_csv(text_of(impl_->store->get("itorl/host/" + std::to_string(r))));
      if (other.size() != 4)
        throw std::runtime_error("a malformed record from rank " + std::to_string(r));
      if (other[0] != mine[0])
        throw core::Error("", "WORLD_SIZE",
                          "is " + mine[0] + " at rank " + std::to_string(spec.rank) + " but " +
                              other[0] + " at rank " + std::to_string(r) +
                              ": every rank of a group needs the same WORLD_SIZE");
      same_host = same_host && other[1] == mine[1];
      wanted = wanted && other[2] == "1";
      same_pids = same_pids && other[3] == mine[3];
    }
    impl_->one_host = same_host && wanted;
    impl_->check_pids = same_pids;
    auto options = c10d::ProcessGroupGloo::Options::create(timeout);
    // The network device as torch.distributed picks it: GLOO_SOCKET_IFNAME's interfaces (a
    // comma-separated list) when given, loopback for a master on loopback, else the address
    // this host's name resolves to.
    const bool loopback = spec.master_addr == "127.0.0.1" || spec.master_addr == "localhost";
    const char* interfaces = std::getenv("GLOO_SOCKET_IFNAME");
    if (interfaces && *interfaces) {
      for (const auto& name : core::split_csv(interfaces))
        if (!name.empty())
          options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(name));
    } else {
      options->devices.push_back(loopback
                                     ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                     : c10d::ProcessGroupGloo::createDefaultDevice());
    }
    options->threads = 1;
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, spec.rank,
                                                               spec.world_size, options);
    impl_->heartbeat = std::make_unique<Heartbeat>(connect_store(spec, false, timeout), spec.rank);
  } catch (const core::Error&) {
    throw;
  } catch (const std::exception& e) {
    throw core::Error("", "ranks",
                      "rank " + std::to_string(spec.rank) + " of " +
                          std::to_string(spec.world_size) + " could not join the group at " +
                          where + ": " + first_line(e.what()));
  }
}

std::vector<int> ProcessGroup::lost_ranks(double seconds) {
  // A rank is gone when its heartbeat does not move over `seconds` (several beats); the store
  // itself gone (its host, rank 0 unless a launcher serves it, stopped) loses rank 0.
  auto beats = [&] {
    std::vector<int64_t> out(static_cast<size_t>(size()));
    for (int r = 0; r < size(); ++r)
      out[static_cast<size_t>(r)] = r == rank() ? 0 : impl_->store->add(beat_key(r), 0);
    return out;
  };
  try {
    const std::vector<int64_t> before = beats();
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    const std::vector<int64_t> after = beats();
    std::vector<int> lost;
    for (int r = 0; r < size(); ++r)
      if (r != rank() && after[static_cast<size_t>(r)] == before[static_cast<size_t>(r)])
        lost.push_back(r);
    return lost;
  } catch (const std::exception&) {
    return {spec_.store_hosted ? -1 : 0};
  }
}

std::string ProcessGroup::describe_lost(const std::vector<int>& lost) const {
  std::string out;
  for (const int r : lost) {
    if (!out.empty()) out += ", ";
    out += r < 0 ? "the store at " + spec_.master_addr + ":" + std::to_string(spec_.master_port) +
                       " is gone"
                 : "rank " + std::to_string(r) + " is lost (its heartbeat stopped)";
  }
  return out;
}

void ProcessGroup::wait_for_peers(const std::string& phase) {
  if (size() == 1) return;
  const std::string base = "itorl/phase/" + std::to_string(impl_->phases++) + "/";
  std::vector<std::string> keys;
  for (int r = 0; r < size(); ++r) keys.push_back(base + std::to_string(r));
  const auto start = std::chrono::steady_clock::now();
  auto seconds = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  // A peer is waited for as long as it beats (up to the phase timeout); one whose heartbeat
  // stands still for the beat timeout is lost.
  const double beat_timeout = std::min(spec_.timeout_seconds, 15.0);
  std::vector<int64_t> last(static_cast<size_t>(size()), -1);
  std::vector<double> moved(static_cast<size_t>(size()), 0);
  auto fail = [&](const std::string& why) {
    throw core::Error("", "ranks",
                      "rank " + std::to_string(rank()) + " waited " +
                          core::format_number(std::round(seconds())) + " s for its peers to " +
                          phase + ": " + why);
  };
  try {
    impl_->store->set(keys[static_cast<size_t>(rank())], bytes_of("1"));
    for (int64_t polls = 0;; ++polls) {
      if (impl_->store->check(keys)) break;
      if (polls % 25 == 0) {  // every half second: who still beats
        for (int r = 0; r < size(); ++r) {
          if (r == rank()) continue;
          const int64_t beat = impl_->store->add(beat_key(r), 0);
          if (beat != last[static_cast<size_t>(r)]) {
            last[static_cast<size_t>(r)] = beat;
            moved[static_cast<size_t>(r)] = seconds();
          } else if (seconds() - moved[static_cast<size_t>(r)] > beat_timeout &&
                     !impl_->store->check({keys[static_cast<size_t>(r)]})) {
            fail(describe_lost({r}) + " (no beat for " + core::format_number(beat_timeout) + " s)");
          }
        }
        if (seconds() > spec_.phase_timeout_seconds)
          fail("they still beat, but did not arrive within ITORL_PHASE_TIMEOUT (" +
               core::format_number(spec_.phase_timeout_seconds) + " s)");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  } catch (const core::Error&) {
    throw;
  } catch (const std::exception&) {
    fail(describe_lost({spec_.store_hosted ? -1 : 0}));
  }
  // Every rank has arrived; a Gloo barrier (at once now) keeps the first to see it from going on
  // to tear the store down (rank 0 at its end) while another still polls it.
  collective("barrier", [&] { impl_->group->barrier()->wait(); });
}

ProcessGroup::~ProcessGroup() = default;

template <class F>
void ProcessGroup::collective(const char* what, const F& f) {
  try {
    f();
  } catch (const std::exception& e) {
    // Which peer: the one whose heartbeat stopped (a few beats' look), if one did.
    const std::string lost =
        describe_lost(lost_ranks(4 * std::chrono::duration<double>(kBeat).count()));
    throw core::Error(
        "", "ranks",
        std::string(what) + " failed on rank " + std::to_string(spec_.rank) +
            (lost.empty() ? " (a peer rank stopped or is unreachable)" : ": " + lost) + ": " +
            first_line(e.what()));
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

std::vector<std::string> ProcessGroup::gather_text(const std::string& what,
                                                   const std::string& text) {
  if (size() == 1) return {text};
  const std::string base = "itorl/gather/" + std::to_string(impl_->phases) + "/";
  std::vector<std::string> out;
  try {
    impl_->store->set(base + std::to_string(rank()), bytes_of(text));
  } catch (const std::exception& e) {
    throw core::Error("", "ranks",
                      "rank " + std::to_string(rank()) + " could not share its " + what + ": " +
                          first_line(e.what()));
  }
  wait_for_peers("share their " + what);
  for (int r = 0; r < size(); ++r) {
    try {
      out.push_back(text_of(impl_->store->get(base + std::to_string(r))));
    } catch (const std::exception& e) {
      throw core::Error("", "ranks",
                        "rank " + std::to_string(rank()) + " could not read rank " +
                            std::to_string(r) + "'s " + what + ": " + first_line(e.what()));
    }
  }
  return out;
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
