#pragma once
// The itorl subcommands, callable from tests: argument parsing and printing around the run layer
// (experiment/). Each returns the process exit code and throws core::Error for bad input (main
// prints it as one line).

#include <signal.h>

#include <cstdint>
#include <string>
#include <vector>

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
