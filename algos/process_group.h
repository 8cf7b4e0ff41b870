#pragma once
// algos::ProcessGroup: the ranks of a data-parallel training, over torch's c10d Gloo backend
// (the backend torch.distributed uses on CPUs). Ranks find each other the way torchrun's do:
// RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT in the environment, rank 0 hosting
// the TCPStore unless ITORL_STORE_HOSTED=1 says the launcher (`itorl train --ranks N`) hosts it,
// or TORCHELASTIC_USE_AGENT_STORE=True that torchrun's agent does.
// The c10d headers stay in process_group.cpp.

#include <torch/torch.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace itorl::algos {

struct ProcessGroupSpec {
  int rank = 0;
  int world_size = 1;
  const char* world_size_from = "WORLD_SIZE";  ///< the variable that gave world_size
  int local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  bool store_hosted = false;    ///< the TCPStore runs elsewhere (a launcher): rank 0 is a client
  std::string store_prefix;     ///< the group's keys under this prefix of the store ("": none)
  double timeout_seconds = 60;  ///< a collective (or joining) waits this long for a peer
  /// wait_for_peers waits this long for peers that still beat (a slow machine's checkpoint).
  double phase_timeout_seconds = 3600;
  /// From RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT, ITORL_STORE_HOSTED,
  /// ITORL_RANK_TIMEOUT and ITORL_PHASE_TIMEOUT (seconds) and torchrun's
  /// TORCHELASTIC_USE_AGENT_STORE and TORCHELASTIC_RESTART_COUNT; without WORLD_SIZE, from
  /// Slurm's srun (SLURM_PROCID, SLURM_STEP_NUM_TASKS or SLURM_NTASKS, SLURM_LOCALID, inside a
  /// job step). Nothing if neither says there is a group; an Error naming the variable if one is
  /// malformed or out of range.
  static std::optional<ProcessGroupSpec> from_environment();
};

class SharedSum;  // process_group.cpp: the sums of ranks on one host, in shared memory

class ProcessGroup {
 public:
  /// Joins the group: blocks until every rank has joined, or the timeout (an Error naming the
  /// address); a rank told another WORLD_SIZE than rank 0 is an Error naming both. Then starts
  /// this rank's heartbeat: a counter in the store raised every 0.5 s by a thread of its own,
  /// which tells the others a slow peer (it beats) from a lost one (it does not).
  explicit ProcessGroup(const ProcessGroupSpec& spec);
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const { return spec_.rank; }
  int size() const { return spec_.world_size; }
  const ProcessGroupSpec& spec() const { return spec_; }

  /// In place, over every rank: the sum. `t` contiguous, float32 or float64. When every rank
  /// runs on this host (and ITORL_SHM is not 0), float32 sums go through a shared-memory
  /// segment instead of Gloo's sockets: each rank copies its values in, waits for the others,
  /// and sums every rank's values in rank order (the same result on every rank; for 2 ranks the
  /// same as Gloo's, since a + b = b + a). A segment is made per tensor size at its first sum.
  void all_reduce_sum(const torch::Tensor& t);
  /// How many sums went through shared memory (the rest: Gloo).
  int64_t shared_memory_reduces() const;
  /// In place: rank `root`'s values on every rank.
  void broadcast(const torch::Tensor& t, int root = 0);
  /// Several tensors broadcast as one buffer (one collective).
  void broadcast(const std::vector<torch::Tensor>& tensors, int root = 0);
  /// Waits until every rank has called it (the same calls in the same order on every rank),
  /// however long a peer takes while its heartbeat goes on (up to phase_timeout_seconds): for
  /// the work ranks do at different speeds (demos, evaluation episodes, checkpoint files). A
  /// peer whose heartbeat stops for min(timeout, 15 s) is an Error naming it; `phase` says what
  /// was waited for ("write their checkpoint files").
  void wait_for_peers(const std::string& phase);
  /// Every rank's `text` (rank order), through the store: what each rank was told (its config),
  /// for checking that they agree.
  std::vector<std::string> gather_text(const std::string& what, const std::string& text);

 private:
  template <class F>
  void collective(const char* what, const F& f);
  // The peers whose heartbeat did not move over `seconds` (-1: the store, served elsewhere,
  // is gone; 0 when rank 0 served it).
  std::vector<int> lost_ranks(double seconds);
  std::string describe_lost(const std::vector<int>& lost) const;
  std::unique_ptr<SharedSum> make_shared_sum(int64_t n);
  ProcessGroupSpec spec_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A TCPStore served by this process on a free loopback port, for ranks it launches (they
/// join with ITORL_STORE_HOSTED=1 and MASTER_PORT = port()). Serves until destroyed.
class StoreHost {
 public:
  StoreHost(int world_size, double timeout_seconds);
  ~StoreHost();
  int port() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace itorl::algos
