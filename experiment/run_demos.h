#pragma once
// How a run gets its demos, read once: generated from the config's suite and seed, or read from
// the demo file the config names (and the config made to describe that file); a trained run's
// own demos again (its demos.h5, or made again from its config.json); another demo file checked
// against a trained run.

#include <memory>
#include <string>

namespace itorl::core {
class Config;
struct DemoSet;
}  // namespace itorl::core

namespace itorl::experiment {

/// Records in `set` how it was made (core::DemoSetSpec::provenance): the config's seed and its
/// suite section (name, preset, sizes), so `itorl info FILE` can say.
void record_provenance(core::DemoSet& set, const core::Config& config);

/// A run trains on the demo file its config names: the file's suite must be the config's (else
/// refused, both named), and the config takes the file's sizes and env options, so that the
/// run's config.json describes what it trained on. Prints what that changed when `show`.
void take_from_demo_file(core::Config& config, const core::DemoSet& demos, const std::string& file,
                         bool show);

/// The demos of a new run: `from_file` (a demo file already read), else the suite generated
/// from the config's seed, its provenance recorded. Every rank makes them (the same from the
/// same seed); only one shows progress.
std::shared_ptr<core::DemoSet> make_run_demos(const core::Config& config, bool show_progress,
                                              std::shared_ptr<core::DemoSet> from_file = nullptr);

/// A trained run's demos: its demos.h5, or (a committed run keeps none) the demos made again
/// from its config.json, checked against its kept policy's demo digest and written to
/// <run>/demos.h5 for the next command. Prints what it did.
core::DemoSet run_demo_set(const std::string& run, const core::Config& config);

/// The demos a command runs a trained run on when given another `file` (eval --demos, render
/// --demos): they must fit the run (`own`, its demos.h5): the same domain and the same
/// observation, action and task parameter dimensions, else refused with both files named. Env
/// options and feature columns that differ (a longer view) are said, not refused.
core::DemoSet demos_for_run(const std::string& run, const core::DemoSet& own,
                            const std::string& file);

}  // namespace itorl::experiment
