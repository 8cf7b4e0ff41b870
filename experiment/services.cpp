#include "experiment/services.h"

#include "algos/run_expert.h"

namespace itorl::experiment {

void wire_services() { algos::install_policy_expert_loader(); }

}  // namespace itorl::experiment
