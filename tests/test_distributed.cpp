#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <signal.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "algos/process_group.h"
#include "algos/run_networks.h"
#include "algos/sac.h"
#include "algos/trainer.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "models/registry.h"
#include "tests/da_fixture.h"
#include "tests/test_support.h"
#include "tests/trainer_fixture.h"

// Data-parallel ranks over c10d Gloo on loopback: a test body runs as every rank, this process
// being rank 0 and the others this binary re-run on the same test alone (ITORL_TEST_RANK).

using namespace itorl;
namespace it = itorl::testing;

namespace {

// Binds loopback port `port` (0: any) and lets it go: the port bound, or -1 if it was taken.
int bind_loopback(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  int bound = -1;
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    socklen_t n = sizeof a;
    getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
    bound = ntohs(a.sin_port);
  }
  close(fd);
  return bound;
}

int free_port() { return bind_loopback(0); }

// The ranks of the running test. In rank 0 (this process) it starts the others; join() waits
// for them and fails the test if one failed.
class TestRanks {
 public:
  explicit TestRanks(int ranks) {
    spec_.world_size = ranks;
    spec_.timeout_seconds = 60;
    if (const char* r = std::getenv("ITORL_TEST_RANK")) {
      spec_.rank = std::atoi(r);
      spec_.master_port = std::atoi(std::getenv("ITORL_TEST_PORT"));
      return;
    }
    spec_.master_port = free_port();
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const std::string filter =
        std::string("--gtest_filter=") + info->test_suite_name() + "." + info->name();
    const std::string port = std::to_string(spec_.master_port);
    for (int k = 1; k < ranks; ++k) {
      const std::string rank = std::to_string(k);
      const pid_t pid = fork();
      if (pid == 0) {
        setenv("ITORL_TEST_RANK", rank.c_str(), 1);
        setenv("ITORL_TEST_PORT", port.c_str(), 1);
        execl("/proc/self/exe", "test_distributed", filter.c_str(), static_cast<char*>(nullptr));
        _exit(127);
      }
      children_.push_back(pid);
    }
  }
  ~TestRanks() { join(); }
  void join() {
    for (size_t k = 0; k < children_.size(); ++k) {
      int status = 0;
      waitpid(children_[k], &status, 0);
      EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "rank " << k + 1 << " failed";
    }
    children_.clear();
  }
  int rank() const { return spec_.rank; }
  const algos::ProcessGroupSpec& spec() const { return spec_; }

 private:
  algos::ProcessGroupSpec spec_;
  std::vector<pid_t> children_;
};

// A fixed SAC batch: 3 demos × 4 samples, grouped, with its policy noise.
struct FixedBatch {
  it::DemoFixture f;
  algos::Batch whole;
  FixedBatch() {
    torch::manual_seed(11);
    std::vector<int64_t> index{0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2};
    std::vector<const core::Demo*> p{&f.demos[0], &f.demos[1], &f.demos[2]};
    whole.demos = models::make_demo_batch(p, index);
    whole.observations = torch::randn({12, it::kS});
    whole.next_observations = torch::randn({12, it::kS});
    whole.actions = torch::rand({12, it::kA}) * 2 - 1;
    whole.rewards = torch::randn({12});
    whole.terminated = (torch::rand({12}) < 0.3).to(torch::kFloat);
    whole.noise = torch::randn({2, 12, it::kA});
  }
  // Rank r of 2: samples 2r, 2r+1 of every demo (the same demos, half the rows).
  algos::Batch half(int r) const {
    std::vector<int64_t> rows, index;
    for (int64_t d = 0; d < 3; ++d)
      for (int64_t j = 0; j < 2; ++j) {
        rows.push_back(4 * d + 2 * r + j);
        index.push_back(d);
      }
    std::vector<const core::Demo*> p{&f.demos[0], &f.demos[1], &f.demos[2]};
    const torch::Tensor at = torch::tensor(rows, torch::kLong);
    algos::Batch b;
    b.demos = models::make_demo_batch(p, index);
    b.observations = whole.observations.index_select(0, at);
    b.next_observations = whole.next_observations.index_select(0, at);
    b.actions = whole.actions.index_select(0, at);
    b.rewards = whole.rewards.index_select(0, at);
    b.terminated = whole.terminated.index_select(0, at);
    b.noise = whole.noise.index_select(1, at);
    return b;
  }
};

std::unique_ptr<algos::SAC> tiny_sac(double lr) {
  torch::manual_seed(3);  // the same networks in every process
  auto actor_options = it::small_actor();
  auto critic_options = it::small_critic();
  actor_options.dropout = critic_options.dropout = 0;
  auto actor = std::make_shared<models::DaActor>(it::da_spec(), actor_options);
  auto critics = [&] {
    return std::make_shared<models::DaCriticEnsemble>(it::da_spec(), critic_options, 2);
  };
  auto c = critics(), t = critics();
  algos::SacOptions o;
  o.actor_lr = o.critic_lr = o.alpha_lr = lr;
  return std::make_unique<algos::SAC>(actor, c, t, it::kA, o);
}

float max_abs(const torch::Tensor& t) { return t.abs().max().item<float>(); }

}  // namespace

// Two ranks on half a batch each, their gradients weighted by their share and summed, against
// one process on the whole batch: every update's gradient, and the parameters after K updates.
// (RMSprop's first steps are sign-like, lr·g/√v: a rounding-level difference in a gradient near
// zero moves a parameter by up to 10·lr, so the parameters are compared at a small lr; the
// gradient comparison carries the test.)
TEST(Distributed, TwoRanksOnHalfBatchesEqualOneRankOnTheWholeBatch) {
  TestRanks ranks(2);
  algos::ProcessGroup group(ranks.spec());
  const FixedBatch batch;
  const double lr = 1e-6;
  auto parallel = tiny_sac(lr);
  std::unique_ptr<algos::SAC> single = ranks.rank() == 0 ? tiny_sac(lr) : nullptr;
  const algos::Batch mine = batch.half(ranks.rank());
  for (int k = 0; k < 3; ++k) {
    parallel->compute_gradients(mine);
    const torch::Tensor g = parallel->gradient_buffer();
    g.mul_(0.5);
    group.all_reduce_sum(g);
    if (single) {
      single->compute_gradients(batch.whole);
      const torch::Tensor h = single->gradient_buffer();
      EXPECT_LT(max_abs(g - h), 1e-5 * (1 + max_abs(h))) << "update " << k;
      EXPECT_GT(max_abs(h), 0.f);
      single->apply_gradients();
    }
    parallel->apply_gradients();
  }
  // Every rank holds the same parameters, and they are the single process's.
  const auto state = parallel->state_buffers();
  std::vector<torch::Tensor> mine_copy;
  for (const auto& t : state) mine_copy.push_back(t.clone());
  group.broadcast(mine_copy);
  for (size_t i = 0; i < state.size(); ++i)
    EXPECT_TRUE(torch::equal(state[i], mine_copy[i])) << "state buffer " << i;
  if (single) {
    const auto other = single->state_buffers();
    EXPECT_LT(max_abs(state[0] - other[0]), 1e-5);
    EXPECT_GT(max_abs(state[0] - tiny_sac(lr)->state_buffers()[0]), 0.f);  // they moved
  }
}

// Ranks on one host sum float32 tensors through shared memory: exact sums over many calls in a
// row (the two alternating slot sets), two sizes (a segment each), float64 through Gloo, every
// rank with the same result, and no segment left in /dev/shm.
TEST(Distributed, SumsOnOneHostGoThroughSharedMemoryAndEqualTheExactSum) {
  TestRanks ranks(2);
  algos::ProcessGroup group(ranks.spec());
  const float r = static_cast<float>(ranks.rank());
  for (int call = 0; call < 5; ++call) {
    for (const int64_t n : {int64_t{1000}, int64_t{7}}) {
      const torch::Tensor t = torch::arange(n, torch::kFloat) * (r + 1) + call;
      group.all_reduce_sum(t);
      // Rank 0 gives i + call, rank 1 gives 2i + call.
      EXPECT_TRUE(torch::equal(t, torch::arange(n, torch::kFloat) * 3 + 2 * call))
          << "call " << call << " size " << n;
    }
  }
  EXPECT_EQ(group.shared_memory_reduces(), 10);
  const torch::Tensor d = torch::full({3}, 0.25 + r, torch::kFloat64);
  group.all_reduce_sum(d);
  EXPECT_TRUE(torch::equal(d, torch::full({3}, 1.5, torch::kFloat64)));
  EXPECT_EQ(group.shared_memory_reduces(), 10);  // float64 went through Gloo
  group.wait_for_peers("finish the test");
  if (ranks.rank() == 0) {  // rank 0 names the segments after its process id
    const std::string mine = "itorl-" + std::to_string(getpid()) + "-";
    for (const auto& e : std::filesystem::directory_iterator("/dev/shm"))
      EXPECT_NE(e.path().filename().string().rfind(mine, 0), 0u) << e.path();
  }
}

namespace {

// A hook that asks for a stop at its rank once the run passes `step` (as a signal would).
struct StopAt : algos::TrainHook {
  int64_t step;
  explicit StopAt(int64_t s) : step(s) {}
  void after_iteration(const algos::TrainStatus& s) override {
    if (s.env_steps >= step) algos::stop_requested().store(true);
  }
};

nlohmann::json two_rank_config(int64_t steps) {
  return it::tiny_train_config(steps, {"ranks=2", "train.checkpoint_every=80"});
}

}  // namespace

// A 2-rank run stopped by one rank's stop request (rank 1 only: the request must reach rank 0)
// and resumed gives the uninterrupted 2-rank run's metrics, and both ranks' checkpoints hold
// bit-identical networks.
TEST(Distributed, StoppedAndResumedTwoRankRunReproducesTheUninterruptedOne) {
  TestRanks ranks(2);
  const auto group = std::make_shared<algos::ProcessGroup>(ranks.spec());
  it::TempDir scratch;  // only rank 0's is used: the ranks share rank 0's folders
  std::string root = scratch.path();
  {
    const torch::Tensor n = torch::zeros({1}, torch::kFloat64);
    if (ranks.rank() == 0) n.fill_(static_cast<double>(getpid()));
    group->broadcast(n);
    root = "/tmp/itorl-distributed-" + std::to_string(static_cast<long>(n.item<double>()));
  }
  if (ranks.rank() == 0) std::filesystem::create_directories(root);
  group->wait_for_peers("make the run folders");
  const auto set = it::config_demos(two_rank_config(240));
  {
    algos::Trainer whole(two_rank_config(240), set, root + "/whole", group);
    whole.run();
  }
  {
    algos::Trainer first(two_rank_config(240), set, root + "/split", group);
    if (ranks.rank() == 1) first.add_hook(std::make_shared<StopAt>(120));
    first.run();
    EXPECT_EQ(first.env_steps(), 120);  // both ranks stopped after the same iteration
    EXPECT_FALSE(first.finished());
  }
  algos::stop_requested().store(false);
  {
    algos::Trainer second(two_rank_config(240), set, root + "/split", group);
    second.resume();
    EXPECT_EQ(second.env_steps(), 120);
    second.run();
  }
  group->wait_for_peers("train both runs");
  if (ranks.rank() == 0) {
    const auto a = it::comparable_metrics(root + "/whole/metrics.csv");
    const auto b = it::comparable_metrics(root + "/split/metrics.csv");
    ASSERT_EQ(a.size(), 3u);  // evaluations at 80, 160, 240
    ASSERT_EQ(a.size(), b.size());
    for (size_t r = 0; r < a.size(); ++r)
      for (size_t c = 0; c < a[r].size(); ++c)
        if (!(std::isnan(a[r][c]) && std::isnan(b[r][c]))) {
          EXPECT_EQ(a[r][c], b[r][c]) << "row " << r << " column " << c;
        }
    EXPECT_EQ(core::read_file(root + "/whole/eval/240.json"),
              core::read_file(root + "/split/eval/240.json"));
    // Rank 1's file of the last set and rank 0's latest.pt: the same networks, bit for bit.
    std::string rank1;
    for (const auto& e : std::filesystem::directory_iterator(root + "/whole/checkpoints"))
      if (e.path().filename().string().rfind("rank1-", 0) == 0) rank1 = e.path();
    ASSERT_FALSE(rank1.empty());
    const auto config = two_rank_config(240);
    auto a0 = algos::make_run_actor(config, *set), a1 = algos::make_run_actor(config, *set);
    algos::load_actor(root + "/whole/checkpoints/latest.pt", *a0);
    algos::load_actor(rank1, *a1);
    const auto p0 = a0->named_parameters(), p1 = a1->named_parameters();
    for (const auto& p : p0) EXPECT_TRUE(torch::equal(p.value(), p1[p.key()])) << p.key();
    std::filesystem::remove_all(root);
  }
}

namespace {

const std::string kTiny =
    " --set suite.preset=tiny --set threads=1 --set train.envs=4 --set train.warmup_steps=40"
    " --set train.eval_every=80 --set train.checkpoint_every=80 --set eval.episodes=2"
    " --set eval.envs=2 --set actor.embed=16 --set actor.heads=2 --set actor.cross_layers=1"
    " --set actor.encoder_layers=1 --set critic.embed=16 --set critic.heads=2"
    " --set critic.cross_layers=1 --set critic.encoder_layers=1 --set sac.batch_size=40";

// Starts `sh -c "exec <command>"` with its output in `log`; returns its pid (our child).
pid_t start(const std::string& command, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string line = "exec " + command + " > " + log + " 2>&1";
    execl("/bin/sh", "sh", "-c", line.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

// Waits up to `seconds` for `pid`; its wait status, or -1 if it still runs.
int wait_for(pid_t pid, double seconds) {
  for (int i = 0; i < seconds * 20; ++i) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return status;
    usleep(50000);
  }
  return -1;
}

bool wait_for_file(const std::string& path, double seconds) {
  for (int i = 0; i < seconds * 20 && !std::filesystem::exists(path); ++i) usleep(50000);
  return std::filesystem::exists(path);
}

// The processes whose parent is `parent` (from /proc).
std::vector<pid_t> children_of(pid_t parent) {
  std::vector<pid_t> out;
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string name = e.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat(e.path() / "stat");
    std::string pid, comm, state;
    long ppid = 0;
    if (stat >> pid >> comm >> state >> ppid && ppid == parent) out.push_back(std::stoi(name));
  }
  return out;
}

bool has_env(pid_t pid, const std::string& var) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/environ");
  std::string entry;
  while (std::getline(in, entry, '\0'))
    if (entry == var) return true;
  return false;
}

bool alive(pid_t pid) { return kill(pid, 0) == 0; }

}  // namespace

TEST(Distributed, LauncherPassesSigtermToEveryRankAndTheRunResumes) {
  it::TempDir dir;
  const std::string run = dir.file("run");
  const pid_t launcher = start(std::string(ITORL_EXE) + " train --ranks 2 --run " + run + kTiny +
                                   " --set train.env_steps=100000000",
                               dir.file("log"));
  ASSERT_TRUE(wait_for_file(run + "/metrics.csv", 120)) << core::read_file(dir.file("log"));
  const auto ranks = children_of(launcher);
  ASSERT_EQ(ranks.size(), 2u);
  kill(launcher, SIGTERM);
  const int status = wait_for(launcher, 90);
  const std::string log = core::read_file(dir.file("log"));
  ASSERT_NE(status, -1) << "the launcher did not stop\n" << log;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << log;
  EXPECT_NE(log.find("checkpoint written"), std::string::npos) << log;
  for (pid_t p : ranks) EXPECT_FALSE(alive(p)) << "rank process " << p << " left behind";
  const auto r = it::run_itorl("train --run " + run + " --resume --set train.env_steps=10");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("ranks: 2"), std::string::npos) << r.out;  // the run's own ranks
  EXPECT_TRUE(std::filesystem::exists(run + "/final.json"));
}

// `itorl suite` starts a run with the stop signals blocked, and forwards a stop once: a stop
// that reaches the launcher before its ranks exist (pending until `itorl train` has its
// handlers) must still stop them, with a checkpoint.
TEST(Distributed, AStopThatArrivesBeforeTheRanksStartStillStopsThem) {
  it::TempDir dir;
  const std::string run = dir.file("run");
  sigset_t term, previous;
  sigemptyset(&term);
  sigaddset(&term, SIGTERM);
  sigprocmask(SIG_BLOCK, &term, &previous);  // inherited by the child, as the suite's are
  const pid_t launcher = start(std::string(ITORL_EXE) + " train --ranks 2 --run " + run + kTiny +
                                   " --set train.env_steps=100000000",
                               dir.file("log"));
  sigprocmask(SIG_SETMASK, &previous, nullptr);
  kill(launcher, SIGTERM);  // pending in the child until it unblocks it
  const int status = wait_for(launcher, 90);
  const std::string log = core::read_file(dir.file("log"));
  if (status == -1) kill(launcher, SIGKILL);  // its ranks follow (PDEATHSIG)
  ASSERT_NE(status, -1) << "the ranks trained on: the stop was lost\n" << log;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << log;
  EXPECT_NE(log.find("checkpoint written"), std::string::npos) << log;
}

TEST(Distributed, AKilledRankStopsTheLauncherNamingItAndTheCheckpointResumes) {
  it::TempDir dir;
  const std::string run = dir.file("run");
  setenv("ITORL_RANK_TIMEOUT", "20", 1);
  const pid_t launcher = start(std::string(ITORL_EXE) + " train --ranks 2 --run " + run + kTiny +
                                   " --set train.env_steps=100000000",
                               dir.file("log"));
  unsetenv("ITORL_RANK_TIMEOUT");
  ASSERT_TRUE(wait_for_file(run + "/checkpoints/latest.pt", 120))
      << core::read_file(dir.file("log"));
  const auto ranks = children_of(launcher);
  ASSERT_EQ(ranks.size(), 2u);
  pid_t victim = -1;
  for (pid_t p : ranks)
    if (has_env(p, "RANK=1")) victim = p;
  ASSERT_NE(victim, -1);
  const auto t0 = std::chrono::steady_clock::now();
  kill(victim, SIGKILL);
  const int status = wait_for(launcher, 20 + 30);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string log = core::read_file(dir.file("log"));
  ASSERT_NE(status, -1) << "the launcher did not stop within the timeout + 30 s\n" << log;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) != 0) << log;
  EXPECT_NE(log.find("rank 1 was killed by signal 9"), std::string::npos) << log;
  for (pid_t p : ranks) EXPECT_FALSE(alive(p)) << "rank process " << p << " left behind";
  std::printf("the launcher stopped %.1f s after rank 1 was killed\n", seconds);
  const auto r = it::run_itorl("train --run " + run + " --resume --set train.env_steps=10");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(run + "/final.json")) << r.out;
}

// After a rank fails, a survivor that ignores the launcher's SIGTERM is killed once the timeout
// + 10 s have passed, and the launcher exits naming it (failpoint trainer.hang: both ranks stop
// iterating and ignore SIGTERM; rank 1 is then killed).
TEST(Distributed, ASurvivorThatIgnoresTheStopIsKilledAfterTheTimeout) {
  it::TempDir dir;
  const std::string run = dir.file("run");
  setenv("ITORL_RANK_TIMEOUT", "3", 1);
  setenv("ITORL_FAILPOINTS", "trainer.hang=30", 1);
  const pid_t launcher = start(std::string(ITORL_EXE) + " train --ranks 2 --run " + run + kTiny +
                                   " --set train.env_steps=100000000",
                               dir.file("log"));
  unsetenv("ITORL_FAILPOINTS");
  unsetenv("ITORL_RANK_TIMEOUT");
  const auto hanging = [&] {
    if (!std::filesystem::exists(dir.file("log"))) return size_t{0};
    const std::string log = core::read_file(dir.file("log"));
    size_t n = 0;
    for (size_t at = log.find("trainer.hang"); at != std::string::npos;
         at = log.find("trainer.hang", at + 1))
      ++n;
    return n;
  };
  for (int i = 0; i < 600 && hanging() < 2; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_EQ(hanging(), 2u) << core::read_file(dir.file("log"));
  const auto ranks = children_of(launcher);
  ASSERT_EQ(ranks.size(), 2u);
  for (pid_t p : ranks)
    if (has_env(p, "RANK=1")) kill(p, SIGKILL);
  const int status = wait_for(launcher, 3 + 10 + 20);
  const std::string log = core::read_file(dir.file("log"));
  if (status == -1) {
    for (pid_t p : ranks) kill(p, SIGKILL);
    kill(launcher, SIGKILL);
  }
  ASSERT_NE(status, -1) << "the launcher waited on a rank that ignores SIGTERM\n" << log;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) != 0) << log;
  EXPECT_NE(log.find("rank 0 did not stop: killed"), std::string::npos) << log;
  for (pid_t p : ranks) EXPECT_FALSE(alive(p)) << "rank process " << p << " left behind";
}

TEST(Distributed, TorchrunVariablesJoinTwoProcessesIntoOneRun) {
  it::TempDir dir;
  const std::string run = dir.file("run");
  const std::string port = std::to_string(free_port());
  std::vector<pid_t> ranks;
  for (int r = 0; r < 2; ++r)
    ranks.push_back(start(
        "env RANK=" + std::to_string(r) + " WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" +
            port + " " + ITORL_EXE + " train --run " + run + kTiny + " --set train.env_steps=160",
        dir.file("log" + std::to_string(r))));
  for (int r = 0; r < 2; ++r) {
    const int status = wait_for(ranks[static_cast<size_t>(r)], 180);
    EXPECT_TRUE(status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == 0)
        << "rank " << r << ":\n"
        << core::read_file(dir.file("log" + std::to_string(r)));
  }
  EXPECT_TRUE(std::filesystem::exists(run + "/final.json"));
  const auto config = nlohmann::json::parse(core::read_file(run + "/config.json"));
  EXPECT_EQ(config.at("ranks").get<int>(), 2);
  const std::string rank0 = core::read_file(dir.file("log0"));
  EXPECT_NE(rank0.find("ranks: 2"), std::string::npos) << rank0;
  EXPECT_EQ(core::read_file(dir.file("log1")), "");  // rank 1 reports nothing
}

namespace {

// torchrun, the launcher of Debian's python3-torch (the libtorch itorl links); "" if absent.
std::string torchrun() {
  for (const char* path : {"/usr/bin/torchrun", "/usr/local/bin/torchrun"})
    if (access(path, X_OK) == 0) return path;
  return "";
}

// Waits for a launcher; one that hangs past `seconds` gets SIGTERM (torchrun passes it to its
// workers), then SIGKILL. Its wait status, or -1.
int finish(pid_t pid, double seconds) {
  int status = wait_for(pid, seconds);
  if (status != -1) return status;
  kill(pid, SIGTERM);
  if (wait_for(pid, 15) == -1) {
    kill(pid, SIGKILL);
    wait_for(pid, 5);
  }
  return -1;
}

// The tiny run these tests train, to 160 env steps without checkpoints, into the folder that
// follows.
std::string tiny_train() {
  return std::string(ITORL_EXE) + " train" + kTiny +
         " --set train.env_steps=160 --set train.checkpoint_every=0 --run ";
}

// The tiny run on 2 ranks of this host (`--ranks 2`) in `run`: the reference of these tests.
void train_on_loopback(const std::string& run) {
  const std::string log = run + ".log";
  const int status = finish(start(tiny_train() + run + " --ranks 2", log), 240);
  ASSERT_TRUE(status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << core::read_file(log);
}

// Two runs' metrics.csv without the time columns, equal value for value (NaN where both are).
void expect_same_metrics(const std::string& run, const std::string& reference) {
  const auto a = it::comparable_metrics(run + "/metrics.csv");
  const auto b = it::comparable_metrics(reference + "/metrics.csv");
  ASSERT_FALSE(b.empty()) << reference;
  ASSERT_EQ(a.size(), b.size()) << run;
  for (size_t r = 0; r < a.size(); ++r) {
    ASSERT_EQ(a[r].size(), b[r].size()) << run;
    for (size_t c = 0; c < a[r].size(); ++c) {
      if (!(std::isnan(a[r][c]) && std::isnan(b[r][c]))) {
        EXPECT_EQ(a[r][c], b[r][c]) << run << ": row " << r << ", column " << c;
      }
    }
  }
}

// Waits for every process of `pids` (their output in `logs`): each must exit 0.
void expect_all_finish(const std::vector<pid_t>& pids, const std::vector<std::string>& logs) {
  for (size_t k = 0; k < pids.size(); ++k) {
    const int status = finish(pids[k], 240);
    EXPECT_TRUE(status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == 0)
        << logs[k] << ":\n"
        << core::read_file(logs[k]);
  }
}

}  // namespace

// `torchrun --no_python itorl train ...` trains the run `--ranks 2` does, on one node of two
// processes and on two nodes of one process meeting at one endpoint (both nodes on loopback
// here). torchrun's agent hosts the store itself (TORCHELASTIC_USE_AGENT_STORE): rank 0 must
// not serve one on the same port.
TEST(Distributed, TorchrunTrainsTheRunRanks2DoesOnOneNodeAndOnTwo) {
  std::string launcher = torchrun();
  if (launcher.empty()) GTEST_SKIP() << "no torchrun (python3-torch: tools/setup.sh installs it)";
  // Debian's torchrun 1.13 fails at its default --redirects/--tee 0 under Python 3.11 (an
  // IntFlag's zero is no longer one of its members: AttributeError in to_map); 1 is the default's
  // effect on the console.
  launcher += " --redirects=1 --tee=1";
  it::TempDir dir;
  const std::string train = tiny_train(), reference = dir.file("ranks");
  train_on_loopback(reference);

  const std::string one = dir.file("one_node");
  expect_all_finish({start(launcher + " --nproc_per_node=2 --master_port=" +
                               std::to_string(free_port()) + " --no_python " + train + one,
                           dir.file("one.log"))},
                    {dir.file("one.log")});

  const std::string two = dir.file("two_nodes");
  const std::string endpoint = "127.0.0.1:" + std::to_string(free_port());
  std::vector<pid_t> nodes;
  std::vector<std::string> logs;
  for (int node = 0; node < 2; ++node) {
    logs.push_back(dir.file("node" + std::to_string(node) + ".log"));
    nodes.push_back(start(launcher + " --nnodes=2 --node_rank=" + std::to_string(node) +
                              " --nproc_per_node=1 --rdzv_endpoint=" + endpoint + " --no_python " +
                              train + two,
                          logs.back()));
  }
  expect_all_finish(nodes, logs);
  for (const std::string& run : {one, two}) {
    ASSERT_TRUE(std::filesystem::exists(run + "/final.json")) << run;
    expect_same_metrics(run, reference);
    const auto config = nlohmann::json::parse(core::read_file(run + "/config.json"));
    EXPECT_EQ(config.at("ranks").get<int>(), 2) << run;
  }
}

namespace {

// Sets variables for one scope, and unsets them after.
class ScopedEnv {
 public:
  explicit ScopedEnv(const std::vector<std::pair<std::string, std::string>>& vars) {
    for (const auto& [k, v] : vars) {
      setenv(k.c_str(), v.c_str(), 1);
      names_.push_back(k);
    }
  }
  ~ScopedEnv() {
    for (const auto& k : names_) unsetenv(k.c_str());
  }

 private:
  std::vector<std::string> names_;
};

}  // namespace

// Slurm's variables make a group only inside a job step of more than one task, never over
// WORLD_SIZE, and never with ITORL_SLURM=0; the port and the store's keys are the step's own.
TEST(Distributed, SlurmVariablesAreReadOnlyInsideAStepOfManyTasks) {
  using Spec = algos::ProcessGroupSpec;
  const std::vector<std::pair<std::string, std::string>> step = {
      {"SLURM_JOB_ID", "4242"}, {"SLURM_STEP_ID", "3"}, {"SLURM_NTASKS", "4"},
      {"SLURM_PROCID", "2"},    {"SLURM_LOCALID", "0"}, {"SLURM_STEP_NUM_NODES", "1"}};
  {
    const ScopedEnv env(step);
    const auto spec = Spec::from_environment();
    ASSERT_TRUE(spec.has_value());
    EXPECT_EQ(spec->world_size, 4);
    EXPECT_EQ(spec->rank, 2);
    EXPECT_STREQ(spec->world_size_from, "SLURM_NTASKS");
    EXPECT_EQ(spec->master_addr, "127.0.0.1");
    EXPECT_EQ(spec->master_port, 20000 + 10 * 242 + 3);
    EXPECT_EQ(spec->store_prefix, "/slurm/4242.3");
  }
  {  // the step's own count wins over the job's
    auto vars = step;
    vars.push_back({"SLURM_STEP_NUM_TASKS", "3"});
    const ScopedEnv env(vars);
    const auto spec = Spec::from_environment();
    ASSERT_TRUE(spec.has_value());
    EXPECT_EQ(spec->world_size, 3);
    EXPECT_STREQ(spec->world_size_from, "SLURM_STEP_NUM_TASKS");
  }
  {  // a batch script's shell: no SLURM_STEP_ID
    auto vars = step;
    vars.erase(vars.begin() + 1);
    const ScopedEnv env(vars);
    EXPECT_FALSE(Spec::from_environment().has_value());
  }
  {  // one task
    auto vars = step;
    vars[2].second = "1";
    vars[3].second = "0";
    const ScopedEnv env(vars);
    EXPECT_FALSE(Spec::from_environment().has_value());
  }
  {  // turned off
    auto vars = step;
    vars.push_back({"ITORL_SLURM", "0"});
    const ScopedEnv env(vars);
    EXPECT_FALSE(Spec::from_environment().has_value());
  }
  {  // torchrun's (or the launcher's) variables first
    auto vars = step;
    vars.push_back({"WORLD_SIZE", "2"});
    vars.push_back({"RANK", "1"});
    const ScopedEnv env(vars);
    const auto spec = Spec::from_environment();
    ASSERT_TRUE(spec.has_value());
    EXPECT_EQ(spec->world_size, 2);
    EXPECT_EQ(spec->rank, 1);
    EXPECT_EQ(spec->master_port, 29500);
    EXPECT_EQ(spec->store_prefix, "");
  }
  {  // many nodes and no MASTER_ADDR; a malformed SLURM_NNODES is not read beside the step's
    auto vars = step;
    vars[5].second = "2";
    vars.push_back({"SLURM_NNODES", "x"});
    const ScopedEnv env(vars);
    try {
      (void)Spec::from_environment();
      ADD_FAILURE() << "no error without MASTER_ADDR on 2 nodes";
    } catch (const core::Error& e) {
      EXPECT_NE(
          std::string(e.what()).find("MASTER_ADDR: is not set, and this Slurm step runs on 2"),
          std::string::npos)
          << e.what();
    }
  }
}

// Slurm's srun variables (no WORLD_SIZE) join two tasks into the run `--ranks 2` trains; the
// port is the job step's (20000 + 10 (SLURM_JOB_ID % 1000) + SLURM_STEP_ID % 10), the address
// loopback on one node. On two
// nodes without MASTER_ADDR, each task says at once what to set.
TEST(Distributed, SlurmVariablesJoinTwoTasksIntoTheRunRanks2Trains) {
  it::TempDir dir;
  const std::string reference = dir.file("ranks"), run = dir.file("slurm");
  train_on_loopback(reference);
  // A job id whose port (20000 + 10 (id % 1000) + step) is free now.
  int job = 0;
  for (int k = 1; k < 1000 && job == 0; ++k) {
    const int id = (getpid() + 37 * k) % 1000;
    if (bind_loopback(20000 + 10 * id) > 0) job = 1000 + id;
  }
  ASSERT_NE(job, 0) << "no free port in 20000-29990";
  auto task = [job](int r, const std::string& more) {
    return "env SLURM_JOB_ID=" + std::to_string(job) +
           " SLURM_STEP_ID=0 SLURM_NTASKS=2 SLURM_STEP_NUM_TASKS=2 SLURM_PROCID=" +
           std::to_string(r) + " SLURM_LOCALID=" + std::to_string(r) + " " + more + " ";
  };
  std::vector<pid_t> tasks;
  std::vector<std::string> logs;
  for (int r = 0; r < 2; ++r) {
    logs.push_back(dir.file("task" + std::to_string(r) + ".log"));
    tasks.push_back(start(task(r, "SLURM_STEP_NUM_NODES=1") + tiny_train() + run, logs.back()));
  }
  expect_all_finish(tasks, logs);
  ASSERT_TRUE(std::filesystem::exists(run + "/final.json"));
  expect_same_metrics(run, reference);
  const std::string lead = core::read_file(logs[0]);
  EXPECT_NE(lead.find("ranks: 2"), std::string::npos) << lead;

  const auto t = std::chrono::steady_clock::now();
  const pid_t alone = start(task(0, "SLURM_STEP_NUM_NODES=2") + tiny_train() + dir.file("two"),
                            dir.file("two.log"));
  const int status = finish(alone, 30);
  const std::string log = core::read_file(dir.file("two.log"));
  EXPECT_TRUE(status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == 1) << log;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(), 10);
  EXPECT_NE(log.find("itorl: error: MASTER_ADDR: is not set, and this Slurm step runs on 2 nodes"),
            std::string::npos)
      << log;
}

// A rank SIGKILLed mid-update under torchrun: the job ends within a bounded time, the lost rank
// named (by rank 0, or by torchrun's summary of the failed worker), and `torchrun ... --resume`
// goes on from the last whole checkpoint set to the end.
TEST(Distributed, ARankKilledUnderTorchrunEndsTheJobNamingItAndTheRunResumes) {
  std::string launcher = torchrun();
  if (launcher.empty()) GTEST_SKIP() << "no torchrun (python3-torch: tools/setup.sh installs it)";
  launcher += " --redirects=1 --tee=1 --nproc_per_node=2 --no_python ";
  it::TempDir dir;
  const std::string run = dir.file("run"), wrapper = dir.file("rank.sh");
  // Rank 1 alone gets the failpoint: torchrun gives every worker the same environment.
  core::write_file_atomic(wrapper, std::string("#!/bin/sh\n") +
                                       "[ \"$RANK\" = 1 ] && export "
                                       "ITORL_FAILPOINTS=trainer.kill_mid_update=60\n"
                                       "exec " +
                                       ITORL_EXE + " \"$@\"\n");
  ASSERT_EQ(chmod(wrapper.c_str(), 0755), 0);
  const std::string train =
      std::string(" train") + kTiny + " --set train.env_steps=480 --run " + run;
  const auto t = std::chrono::steady_clock::now();
  const int status = finish(start("env ITORL_RANK_TIMEOUT=5 " + launcher + " --master_port=" +
                                      std::to_string(free_port()) + " " + wrapper + train,
                                  dir.file("killed.log")),
                            240);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  const std::string log = core::read_file(dir.file("killed.log"));
  EXPECT_TRUE(status != -1 && !(WIFEXITED(status) && WEXITSTATUS(status) == 0)) << log;
  EXPECT_LT(took, 120) << log;
  EXPECT_TRUE(log.find("rank 1 is lost") != std::string::npos ||
              log.find("local_rank: 1") != std::string::npos)
      << log;
  EXPECT_FALSE(std::filesystem::exists(run + "/final.json")) << log;
  ASSERT_TRUE(std::filesystem::exists(run + "/checkpoints/latest.pt")) << log;
  // Resumed by the same launcher, without the failpoint.
  const std::string again = dir.file("resumed.log");
  expect_all_finish({start(launcher + " --master_port=" + std::to_string(free_port()) + " " +
                               ITORL_EXE + " train --resume --run " + run,
                           again)},
                    {again});
  const std::string resumed = core::read_file(again);
  EXPECT_NE(resumed.find("resumed at "), std::string::npos) << resumed;
  EXPECT_TRUE(std::filesystem::exists(run + "/final.json")) << resumed;
}

namespace {

// Two network namespaces joined by a veth pair: two "hosts", 10.231.0.1 and 10.231.0.2, that
// reach each other only over the pair. Removed with this object (deleting a namespace deletes
// its end of the pair, and so the pair).
class TwoHosts {
 public:
  TwoHosts() {
    const std::string tag = std::to_string(getpid() % 100000);
    for (int h = 0; h < 2; ++h) {
      names_[h] = std::string("itorl") + "ab"[h] + tag;
      links_[h] = std::string("itv") + "ab"[h] + tag;  // interface names have at most 15 bytes
    }
    const std::vector<std::string> steps = {
        "ip netns add " + names_[0],
        "ip netns add " + names_[1],
        "ip link add " + links_[0] + " type veth peer name " + links_[1],
        "ip link set " + links_[0] + " netns " + names_[0],
        "ip link set " + links_[1] + " netns " + names_[1],
        "ip -n " + names_[0] + " addr add " + address(0) + "/24 dev " + links_[0],
        "ip -n " + names_[1] + " addr add " + address(1) + "/24 dev " + links_[1],
        "ip -n " + names_[0] + " link set " + links_[0] + " up",
        "ip -n " + names_[1] + " link set " + links_[1] + " up",
        "ip -n " + names_[0] + " link set lo up",
        "ip -n " + names_[1] + " link set lo up"};
    for (const auto& step : steps)
      if (std::system((step + " > /dev/null 2>&1").c_str()) != 0) {
        why_not_ = "'" + step + "' failed (network namespaces need root and iproute2)";
        return;
      }
  }
  ~TwoHosts() {
    for (const auto& n : names_) (void)std::system(("ip netns del " + n + " 2>/dev/null").c_str());
  }
  TwoHosts(const TwoHosts&) = delete;
  TwoHosts& operator=(const TwoHosts&) = delete;

  const std::string& why_not() const { return why_not_; }
  static std::string address(int host) { return host == 0 ? "10.231.0.1" : "10.231.0.2"; }
  // `command` run on host h, Gloo on its end of the pair.
  std::string on(int host, const std::string& command) const {
    return "ip netns exec " + names_[host] + " env GLOO_SOCKET_IFNAME=" + links_[host] + " " +
           command;
  }
  // Bytes host h sent over the pair.
  long long sent(int host) const {
    const std::string file = "/tmp/itorl-sent-" + names_[host];
    (void)std::system(
        (on(host, "cat /sys/class/net/" + links_[host] + "/statistics/tx_bytes") + " > " + file)
            .c_str());
    const std::string text = core::read_file(file);
    std::filesystem::remove(file);
    return std::atoll(text.c_str());
  }

 private:
  std::string names_[2], links_[2], why_not_;
};

}  // namespace

// One rank on each of two hosts (network namespaces), MASTER_ADDR the first's address, the
// sums over Gloo (ITORL_SHM=0: the hosts share /dev/shm here, as two machines would not): the
// run's metrics equal the same run's on one host's loopback.
TEST(Distributed, TwoRanksOnTwoHostsTrainTheRunOneHostDoes) {
  const TwoHosts hosts;
  if (!hosts.why_not().empty()) GTEST_SKIP() << hosts.why_not();
  it::TempDir dir;
  const std::string train = tiny_train(), reference = dir.file("loopback");
  train_on_loopback(reference);

  const std::string run = dir.file("two_hosts");
  std::vector<pid_t> ranks;
  std::vector<std::string> logs;
  for (int r = 0; r < 2; ++r) {
    logs.push_back(dir.file("host" + std::to_string(r) + ".log"));
    ranks.push_back(start(hosts.on(r, "ITORL_SHM=0 RANK=" + std::to_string(r) +
                                          " WORLD_SIZE=2 MASTER_ADDR=" + TwoHosts::address(0) +
                                          " MASTER_PORT=29511 " + train + run),
                          logs.back()));
  }
  expect_all_finish(ranks, logs);
  ASSERT_TRUE(std::filesystem::exists(run + "/final.json"));
  expect_same_metrics(run, reference);
  // The gradients went over the pair (the store's traffic alone is a few kB).
  EXPECT_GT(hosts.sent(1), 100000) << "host 1 sent little over the pair";
}

// A rank SIGKILLed mid-update on the other host: the survivor names it within seconds (its
// heartbeat stops arriving over the pair).
TEST(Distributed, ARankKilledOnTheOtherHostIsNamedWithinSeconds) {
  const TwoHosts hosts;
  if (!hosts.why_not().empty()) GTEST_SKIP() << hosts.why_not();
  it::TempDir dir;
  const std::string train = std::string(ITORL_EXE) + " train" + kTiny +
                            " --set train.env_steps=4000 --run " + dir.file("run");
  auto rank = [&](int r, const std::string& more) {
    return hosts.on(r, "ITORL_SHM=0 ITORL_RANK_TIMEOUT=5 RANK=" + std::to_string(r) +
                           " WORLD_SIZE=2 MASTER_ADDR=" + TwoHosts::address(0) +
                           " MASTER_PORT=29512 " + more + " " + train);
  };
  const pid_t lead = start(rank(0, ""), dir.file("host0.log"));
  const pid_t doomed =
      start(rank(1, "ITORL_FAILPOINTS=trainer.kill_mid_update=20"), dir.file("host1.log"));
  const int died = finish(doomed, 120);
  const auto t = std::chrono::steady_clock::now();
  // `ip netns exec` runs the rank as its child: the status is the shell's, 128 + SIGKILL.
  EXPECT_TRUE(died != -1 && ((WIFSIGNALED(died) && WTERMSIG(died) == SIGKILL) ||
                             (WIFEXITED(died) && WEXITSTATUS(died) == 128 + SIGKILL)))
      << core::read_file(dir.file("host1.log"));
  const int status = finish(lead, 60);
  const std::string log = core::read_file(dir.file("host0.log"));
  EXPECT_TRUE(status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == 1) << log;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count(), 20) << log;
  EXPECT_NE(log.find("rank 1 is lost"), std::string::npos) << log;
}

namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

bool exited_with(int status, int code) {
  return status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == code;
}

// `env` for rank `rank` of a group of `world` on loopback port `port`, with short timeouts.
std::string rank_env(int rank, int world, int port, const std::string& more = "") {
  return "env ITORL_RANK_TIMEOUT=5 RANK=" + std::to_string(rank) +
         " WORLD_SIZE=" + std::to_string(world) +
         " MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port) + " " + more + " ";
}

// Waits for `doomed` to die of its SIGKILL failpoint, then for `lead` to exit 1 within 20 s of
// it; `lead`'s output.
std::string survivor_of(pid_t doomed, pid_t lead, const std::string& doomed_log,
                        const std::string& lead_log) {
  const int died = finish(doomed, 120);
  const auto t = std::chrono::steady_clock::now();
  EXPECT_TRUE(died != -1 && WIFSIGNALED(died) && WTERMSIG(died) == SIGKILL)
      << core::read_file(doomed_log);
  const int status = finish(lead, 60);
  const std::string log = core::read_file(lead_log);
  EXPECT_TRUE(exited_with(status, 1)) << log;
  EXPECT_LT(seconds_since(t), 20) << log;
  return log;
}

}  // namespace

// A rank SIGKILLed between its gradients and their sum: the other exits within seconds with one
// line naming it, over Gloo's sockets and over shared memory alike.
TEST(Distributed, ARankKilledMidUpdateIsNamedByTheOtherWithinSeconds) {
  for (const std::string shm : {"0", "1"}) {
    it::TempDir dir;
    const int port = free_port();
    const std::string train = tiny_train() + dir.file("run") + " --set train.env_steps=4000";
    const pid_t lead = start(rank_env(0, 2, port, "ITORL_SHM=" + shm) + train, dir.file("log0"));
    const pid_t doomed = start(
        rank_env(1, 2, port, "ITORL_SHM=" + shm + " ITORL_FAILPOINTS=trainer.kill_mid_update=20") +
            train,
        dir.file("log1"));
    const std::string log = survivor_of(doomed, lead, dir.file("log1"), dir.file("log0"));
    EXPECT_NE(log.find("itorl: error: ranks: all-reduce failed on rank 0: rank 1 is lost (its "
                       "heartbeat stopped)"),
              std::string::npos)
        << "ITORL_SHM=" << shm << ":\n"
        << log;
  }
}

// A rank SIGKILLed halfway through its checkpoint file: the other names it within seconds, the
// previous set stays the latest, and --resume goes on from it to the end.
TEST(Distributed, ARankKilledWritingItsCheckpointLeavesThePreviousSetAndTheRunResumes) {
  it::TempDir dir;
  const std::string run = dir.file("run");
  const std::string train = std::string(ITORL_EXE) + " train" + kTiny +
                            " --set train.env_steps=320 --run " + run;  // checkpoints every 80
  int port = free_port();
  const pid_t lead = start(rank_env(0, 2, port) + train, dir.file("log0"));
  const pid_t doomed =
      start(rank_env(1, 2, port, "ITORL_FAILPOINTS=checkpoint.kill_mid_write=2") + train,
            dir.file("log1"));  // its second checkpoint file, at 160 env steps
  const std::string log = survivor_of(doomed, lead, dir.file("log1"), dir.file("log0"));
  EXPECT_NE(log.find("for its peers to write their checkpoint files: rank 1 is lost"),
            std::string::npos)
      << log;
  // Both go on from the set at 80 env steps; the half-written file is removed at the start.
  port = free_port();
  const pid_t again0 =
      start(rank_env(0, 2, port) + ITORL_EXE + " train --resume --run " + run, dir.file("resume0"));
  const pid_t again1 =
      start(rank_env(1, 2, port) + ITORL_EXE + " train --resume --run " + run, dir.file("resume1"));
  expect_all_finish({again0, again1}, {dir.file("resume0"), dir.file("resume1")});
  const std::string resumed = core::read_file(dir.file("resume0"));
  EXPECT_NE(resumed.find("resumed at 80 env steps"), std::string::npos) << resumed;
  EXPECT_TRUE(std::filesystem::exists(run + "/final.json"));
  for (const auto& e : std::filesystem::directory_iterator(run + "/checkpoints"))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

// A rank whose disk is slower (each checkpoint file 4 s late) with a collective timeout of 2 s:
// the other waits for it while its heartbeat goes on, and the run ends as it should.
TEST(Distributed, ARankOnASlowerMachineIsWaitedForNotTimedOut) {
  it::TempDir dir;
  const std::string train = std::string(ITORL_EXE) + " train" + kTiny +
                            " --set train.env_steps=160 --run " + dir.file("run");
  const int port = free_port();
  const std::string fast =
      "env ITORL_RANK_TIMEOUT=2 RANK=0 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 "
      "MASTER_PORT=" +
      std::to_string(port) + " ";
  const std::string slow =
      "env ITORL_RANK_TIMEOUT=2 ITORL_FAILPOINTS=checkpoint.slow_write RANK=1 "
      "WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" +
      std::to_string(port) + " ";
  expect_all_finish({start(fast + train, dir.file("log0")), start(slow + train, dir.file("log1"))},
                    {dir.file("log0"), dir.file("log1")});
  EXPECT_TRUE(std::filesystem::exists(dir.file("run") + "/final.json"));
}

// Faults at the rendezvous, each a one-line error within seconds: the port taken, a master that
// never comes, ranks told different WORLD_SIZEs, ranks given different configs.
TEST(Distributed, RendezvousFaultsAreClearErrorsWithinSeconds) {
  struct Rank {
    int rank, world;
    std::string extra, expect;
  };
  struct Case {
    std::string name;
    bool taken_port;  ///< the port someone else listens on; else a free one drawn at its turn
    std::vector<Rank> ranks;
  };
  // A port someone else listens on.
  const int taken_fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(bind(taken_fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(listen(taken_fd, 1), 0);
  socklen_t n = sizeof a;
  getsockname(taken_fd, reinterpret_cast<sockaddr*>(&a), &n);
  const int taken = ntohs(a.sin_port);
  const std::vector<Case> cases = {
      {"port in use",
       true,
       {{0, 2, "", "could not join the group at 127.0.0.1:" + std::to_string(taken)}}},
      {"no master", false, {{1, 2, "", "rank 1 of 2 could not join the group at"}}},
      {"world sizes",
       false,
       {{0, 2, "", "WORLD_SIZE: is 2 at rank 0 but 3 at rank 1"},
        {1, 3, "", "WORLD_SIZE: is 3 at rank 1 but 2 at rank 0"}}},
      {"configs",
       false,
       {{0, 2, "",
         "rank 1 was given another config than rank 0, first at train.env_steps: 160 at rank 0, "
         "200 at rank 1"},
        {1, 2, " --set train.env_steps=200", "rank 1 was given another config than rank 0"}}},
  };
  for (const auto& c : cases) {
    it::TempDir dir;
    // Drawn just before its ranks start, so that no other test (ctest -j) can take it between.
    const int port = c.taken_port ? taken : free_port();
    std::vector<pid_t> pids;
    for (size_t r = 0; r < c.ranks.size(); ++r)
      pids.push_back(start(rank_env(c.ranks[r].rank, c.ranks[r].world, port) + tiny_train() +
                               dir.file("run") + c.ranks[r].extra,
                           dir.file("log" + std::to_string(r))));
    const auto t = std::chrono::steady_clock::now();
    for (size_t r = 0; r < pids.size(); ++r) {
      const int status = finish(pids[r], 60);
      const std::string log = core::read_file(dir.file("log" + std::to_string(r)));
      EXPECT_TRUE(exited_with(status, 1)) << c.name << ", rank " << r << ":\n" << log;
      EXPECT_NE(log.find("itorl: error: "), std::string::npos) << c.name << ":\n" << log;
      EXPECT_NE(log.find(c.ranks[r].expect), std::string::npos) << c.name << ":\n" << log;
    }
    EXPECT_LT(seconds_since(t), 30) << c.name << " (port " << port << ")";
  }
  close(taken_fd);
}
