#pragma once
// algos checkpoints: the pieces every checkpoint is made of, so that a run continues exactly:
// modules loaded with their shapes checked, the Rng and torch's generator state as tensors, the
// actor of a checkpoint for eval and render, and archives written atomically (a crash never
// leaves a half-written checkpoint).
//
// Layout of a trainer checkpoint (checkpoints/latest.pt: a torch archive behind a header with
// its size and CRC-32, save_archive):
//   actor, critics, targets, actor_rmsprop, critic_rmsprop, alpha_rmsprop, log_alpha, updates
//                                  the algorithm (SAC; BC: actor, bc_rmsprop, updates). critics
//                                  and targets are ensembles (CriticEnsemble); *_rmsprop hold
//                                  square_avg (one flat buffer) and steps (FlatOptimizer); with
//                                  sac.optimizer "adam" they are *_adam, with exp_avg too. itorl
//                                  < 0.3 wrote critic1, critic2, target1, target2 and torch
//                                  optimisers (actor_opt, ...): those still load, mapped.
//   replay/...                     the replay buffers (ReplayBuffer::save)
//   trainer/counters               env steps, finished episodes, successes, statistics count
//   trainer/stat_sum, trainer/elapsed, trainer/rng, trainer/torch_rng
//   episode/<i>/demo_seed, start, actions   the episodes in progress (Collector::save)

#include <torch/torch.h>

#include <functional>
#include <string>

#include "core/rng.h"
#include "models/networks.h"

namespace itorl::algos {

/// Loads `module` from `archive` and checks that every parameter and buffer kept its shape
/// (torch's own load silently replaces a tensor of another shape); an Error names the first
/// that differs, under `where`.
void load_checked(torch::serialize::InputArchive& archive, torch::nn::Module& module,
                  const std::string& where);

/// A Rng's state as a tensor (kLong), and back.
torch::Tensor rng_tensor(const core::Rng& rng);
core::Rng rng_from(const torch::Tensor& state);
/// The state of torch's global CPU generator (dropout, sampling), and setting it.
torch::Tensor generator_state();
void set_generator_state(const torch::Tensor& state);

/// Writes an archive filled by `write` to `path` atomically (temporary name, then rename),
/// creating its folder, behind a header with its size and CRC-32 (checkpoint.cpp): a full
/// disk or a file-size limit is an Error and leaves the previous file intact.
void save_archive(const std::string& path,
                  const std::function<void(torch::serialize::OutputArchive&)>& write);
/// Loads `path` and hands it to `read`; an Error names the file when it is missing, truncated
/// or made by another configuration (torch's error said in words).
void load_archive(const std::string& path,
                  const std::function<void(torch::serialize::InputArchive&)>& read);

/// The torch archive inside checkpoint file `path`, its size and checksum verified: an Error
/// names the file if it is missing, truncated, extended or corrupt (a flipped byte anywhere).
std::string read_checkpoint_payload(const std::string& path);
/// Opens checkpoint `path` (read_checkpoint_payload) as `archive`; `payload` holds its bytes
/// and must outlive the reads.
void read_archive(const std::string& path, torch::serialize::InputArchive& archive,
                  std::string& payload);

/// Loads the actor of a checkpoint file into `actor`; returns the env steps the checkpoint was
/// written at (trainer/counters), or -1 for a file without them (an exported policy.pt).
int64_t load_actor(const std::string& checkpoint, models::Actor& actor);

}  // namespace itorl::algos
