#pragma once
// Demo files: DemoSets in HDF5, laid out like a Minari dataset so that any HDF5 tool
// (h5py, h5dump, Minari's own readers) can open them.
//
//   /                          attributes: itorl_format (1), suite, env_options (JSON text),
//                              observation_dim, action_dim, feature_dim, task_param_dim,
//                              feature_names (comma-separated), total_episodes, total_steps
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

}  // namespace itorl::core
