#pragma once
// Demo files: DemoSets in HDF5, laid out like a Minari dataset so that any HDF5 tool
// (h5py, h5dump, Minari's own readers) can open them.
//
//   /                          attributes: itorl_format (1), suite, env_options (JSON text),
//                              observation_dim, action_dim, feature_dim, task_param_dim,
//                              feature_names (comma-separated), total_episodes, total_steps,
//                              provenance (JSON text, optional: the seed and suite section that
//                              made the set)
//   /episode_<i>/              attributes: id, split, map_id, map_seed, start, goal, task_param
//       observations           float32 (T+1, S)   s_0 ... s_T, the final observation included
//       actions                float32 (T, A)
//       rewards                float64 (T)
//       terminations           uint8   (T)
//       truncations            uint8   (T)
//       infos/features         float32 (T+1, F)   reward features (maze: true x, y)

#include <string>

#include "core/demo.h"

namespace itorl::core {

/// The version written to the itorl_format attribute; read_demo_file refuses others.
inline constexpr int kDemoFileFormat = 1;

/// Writes `demos` to `path` atomically (temporary file, then rename). Validates first.
void write_demo_file(const std::string& path, const DemoSet& demos);

/// Reads and validates a demo file. Every problem (not HDF5, missing group, dataset or
/// attribute, wrong dtype or shape, NaN or Inf, unknown split) is an Error that names the
/// file, the episode and the field.
DemoSet read_demo_file(const std::string& path);

/// 16 hex digits: a 64-bit FNV-1a digest of the suite name and of every demo's task and
/// numbers, bit for bit, in order (not of env_options or notes): what a demo file holds, so a
/// set and its copy read back from a file give the same. An exported policy records its run's,
/// so that demos made again from the run's config (a committed run keeps no demos.h5) are
/// checked against those it trained on.
std::string demo_digest(const DemoSet& demos);

}  // namespace itorl::core
