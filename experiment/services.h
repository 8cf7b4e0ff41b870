#pragma once
// The composition root: what the domains (envs/, no torch) get from the torch layers, wired in
// one place. Today one service: a trained policy folder (or run folder) acting as a domain's
// expert (envs::PolicyExpert; control/pusher records its demos with one). Idempotent;
// train_run and make_run_demos call it, so a program that trains or makes a run's demos through
// the run layer needs nothing more; `itorl` calls it at start for every command.

namespace itorl::experiment {

void wire_services();

}  // namespace itorl::experiment
