#pragma once
// Fault injection for tests, as storage engines do it. ITORL_FAILPOINTS="name=N[,name=N]..."
// makes failpoint("name") true from its N-th call on (counted from 1, per process). With the
// variable unset, as in every real run, a failpoint is one predictable branch.
//
// Failpoints (grep for them): collector.nan_reward (a step's reward is NaN before it is stored),
// replay.nan_reward (a sampled batch's first reward is NaN), trainer.kill_after_evaluation (the
// process kills itself with SIGKILL right after an evaluation's metrics row and events),
// trainer.hang (before an iteration the process ignores SIGTERM and sleeps for ever),
// trainer.kill_mid_update (SIGKILL between an update's gradients and their all-reduce),
// checkpoint.kill_mid_write (SIGKILL with half of a checkpoint file written),
// checkpoint.slow_write (a checkpoint file takes 4 s longer: a slower machine's disk),
// run.kill_before_final (SIGKILL once a finished run's final checkpoint is written, before its
// final.json).

namespace itorl::core {

/// Throws an Error naming ITORL_FAILPOINTS when its text is not "name=N[,name=N]..." with known
/// names and whole N from 1 ("name" alone is name=1). Commands call it first; a refused variable
/// makes no failpoint fire.
void check_failpoints();

/// True once `name`'s call count reached its threshold in ITORL_FAILPOINTS.
bool failpoint(const char* name);

}  // namespace itorl::core
