// itorl: the command line (tools/commands.h).

#include <cstdio>
#include <exception>

#include "algos/run_expert.h"
#include "core/allocator.h"
#include "core/error.h"
#include "tools/commands.h"

int main(int argc, char** argv) {
  itorl::core::keep_freed_memory();  // before the first allocation of a training
  try {
    itorl::algos::install_control_expert_loader();  // control/pusher's trained expert
    return itorl::tools::run_cli(argc, argv);
  } catch (const itorl::core::Error& e) {
    std::fprintf(stderr, "itorl: error: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "itorl: internal error: %s\n", e.what());
  }
  return 1;
}
