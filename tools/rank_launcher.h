#pragma once
// `itorl train --ranks N` on one machine: starts N `itorl train` processes as ranks 0..N-1 of
// one data-parallel run (torchrun's variables, a TCPStore served here on a free loopback port)
// and supervises them.

#include <string>
#include <vector>

namespace itorl::tools {

/// Runs `itorl train <train_args>` as `ranks` processes and waits for them. Ctrl-C, SIGTERM and
/// SIGHUP are passed on to every rank (each takes part in one collective checkpoint and exits
/// 0). A rank that fails or dies is named on stderr; the others are then stopped (SIGTERM, and
/// SIGKILL after `timeout_seconds` + 10 s) and the launcher returns 1. The ranks get SIGTERM if
/// the launcher itself dies. Returns 0 when every rank exited 0.
int launch_ranks(int ranks, const std::vector<std::string>& train_args, double timeout_seconds);

}  // namespace itorl::tools
