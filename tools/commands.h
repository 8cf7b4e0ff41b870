#pragma once
// The itorl subcommands, callable from tests. Each returns the process exit code and throws
// core::Error for bad input (main prints it as one line).

#include <signal.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace itorl::core {
class Config;
struct DemoSet;
}  // namespace itorl::core
namespace itorl::models {
class Actor;
}  // namespace itorl::models

namespace itorl::tools {

/// itorl demos --suite NAME --out FILE [--preset P] [--config FILE] [--set k=v]... [--list]
int command_demos(const std::vector<std::string>& args);
/// itorl info [FILE] [--plugin LIB]: a demo file's summary, or what is registered.
int command_info(const std::vector<std::string>& args);
/// itorl render --demos FILE --index N --out FILE.png|svg [--obstacles SEED] [--replay]
int command_render(const std::vector<std::string>& args);
/// itorl train --config FILE --run DIR [--set k=v]... [--resume]
int command_train(const std::vector<std::string>& args);
/// itorl eval --run DIR [--split S] [--episodes N]
int command_eval(const std::vector<std::string>& args);
/// itorl export --run DIR --out DIR: the run's actor as a policy folder (algos/policy_file.h).
int command_export(const std::vector<std::string>& args);
/// Exports a finished run's actor (its latest checkpoint) to algos::kept_policy_folder(run) (what
/// `itorl eval`, `render --run` and `report --run` use when the run has no checkpoint), whole or
/// not at all; nothing if it is there already or the run has no checkpoint. Returns the folder
/// and the policy's size, or "" if it did nothing.
std::string keep_run_policy(const std::string& run);
/// Records in `set` how it was made (core::DemoSetSpec::provenance): the config's seed and its
/// suite section (name, preset, sizes), so `itorl info FILE` can say.
void record_provenance(core::DemoSet& set, const core::Config& config);
/// A trained run's demos: its demos.h5, or (a committed run keeps none) the demos made again
/// from its config.json, checked against its kept policy's demo digest and written to
/// <run>/demos.h5 for the next command. Prints what it did.
core::DemoSet run_demo_set(const std::string& run, const core::Config& config);
/// A trained run's actor: from checkpoints/latest.pt, else from algos::kept_policy_folder(run).
/// `source` says which, for progress output ("checkpoint at N env steps").
struct TrainedActor {
  std::shared_ptr<models::Actor> actor;
  int64_t env_steps = 0;
  std::string source;
};
/// Throws a core::Error naming both places when the run has neither.
TrainedActor load_trained_actor(const std::string& run, const core::Config& config,
                                const core::DemoSet& own);
/// itorl plot --run DIR: learning curves to DIR/plots/.
int command_plot(const std::vector<std::string>& args);
/// itorl report --run DIR [--out FILE] [--episodes N]: the run's report.html (tools/report.cpp).
int command_report(const std::vector<std::string>& args);
/// render --run: the trained agent on demo `index` (and its attention map when attention_out is
/// set), of the run's demos.h5 or of `other_demos` if not empty (a demo file that fits the run).
int render_run(const std::string& run, const std::string& split, int index, const std::string& out,
               const std::string& attention_out, const uint64_t* obstacle_seed, int size,
               const std::string& other_demos = "");
/// `count` of itorl eval's episodes on `split` of a trained run (their demos, worlds and starts),
/// spread evenly over the evaluation, as one grid picture with each episode's outcome: what
/// `--grid N` draws, a fair picture of the success rate.
int render_run_grid(const std::string& run, const std::string& split, int count,
                    const std::string& out, int size);
/// itorl study FILE.json | NAME [--parallel N] [--out DIR] [--list] [--table] (`itorl suite`,
/// its old name, still runs it)
int command_study(const std::vector<std::string>& args);
/// itorl check [--suite NAME]... [--preset P] [--plugin LIB]: the env conformance check.
int command_check(const std::vector<std::string>& args);
/// The signals that stop `itorl train` and `itorl study` with a checkpoint: INT, TERM, HUP.
sigset_t stop_signals();
/// Dispatches argv[1] to a command; prints usage for none or --help.
int run_cli(int argc, char** argv);

}  // namespace itorl::tools
