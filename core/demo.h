#pragma once
// core::Demo and core::DemoSet: expert demonstrations and the metadata of the task each one
// defines. In imitator learning a task is handed to the policy as one demonstration, so a Demo
// carries everything an env needs to set that task up again (map, start, goal).

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace itorl::core {

/// Row-major float matrix: rows are time steps, so a row is one observation or action and the
/// memory layout matches HDF5 datasets and torch tensors.
using MatrixRF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
/// The same in double precision (an env's full state, restored exactly).
using MatrixRD = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// The split names of a DemoSet. Evaluation calls the train split "seen".
inline constexpr const char* kSplitTrain = "train";
inline constexpr const char* kSplitNewDemo = "new_demo";
inline constexpr const char* kSplitNewMap = "new_map";
/// All splits, in the order they are reported.
const std::vector<std::string>& split_names();

/// What defines one task: the map, where the episode starts and what it must reach.
struct TaskInfo {
  std::string split = kSplitTrain;  ///< "train", "new_demo" or "new_map"
  int map_id = 0;                   ///< index of the map within the suite
  uint64_t map_seed = 0;            ///< seed the map's layout is generated from
  std::vector<double> start;        ///< start configuration (maze: x, y)
  std::vector<double> goal;         ///< goal (maze: x, y)
  std::vector<float> task_param;    ///< ω, the task parameter the critic may see (W)
};

/// One demonstration of T steps. Observations include the final one (Minari's convention):
/// observations has T+1 rows, actions, rewards, terminations and truncations T.
struct Demo {
  TaskInfo task;
  MatrixRF observations;              ///< (T+1, S) s_0 ... s_T
  MatrixRF actions;                   ///< (T, A)   a_t taken in s_t
  MatrixRF features;                  ///< (T+1, F) the env's reward feature space (maze: true x, y)
  std::vector<double> rewards;        ///< (T) env reward after a_t
  std::vector<uint8_t> terminations;  ///< (T) 1 where the episode ended inside the MDP
  std::vector<uint8_t> truncations;   ///< (T) 1 where the time limit ended it
  /// (T+1, E) the env's full state at each step, for envs that restore demo states from more
  /// than the observation shows (physics: positions and velocities); empty (0 columns) if none.
  MatrixRD env_states;

  /// Number of steps T.
  int length() const { return static_cast<int>(actions.rows()); }
};

/// The demo step t in 0 .. T-1 (a state with an action) whose features are nearest to
/// `feature` (F values) in squared Euclidean distance, the first of equals; that squared
/// distance in *squared_distance if given. R_Itor's nearest neighbour and the track policy's.
/// A demo of 0 steps gives 0 with an infinite distance.
int nearest_step(const Demo& demo, const float* feature, double* squared_distance = nullptr);
/// The same in observation space: the step t in 0 .. T-1 whose observation s_t is nearest to
/// `observation` (S values). What the track policy matches on with `track.match=observation`.
int nearest_observation(const Demo& demo, const float* observation,
                        double* squared_distance = nullptr);

/// What every demo of a set shares: dimensions, names and how the env was configured.
struct DemoSetSpec {
  std::string suite;  ///< task suite name, e.g. "maze/single/obs/coord"
  nlohmann::json env_options = nlohmann::json::object();  ///< options the env was built with
  int observation_dim = 0;                                ///< S
  int action_dim = 0;                                     ///< A
  int feature_dim = 0;                                    ///< F
  int task_param_dim = 0;                                 ///< W
  std::vector<std::string> feature_names;                 ///< F names, e.g. {"x", "y"}
  /// How the set was made, when itorl made it: {"seed": the config's seed, "suite": its suite
  /// section (name, preset and sizes)}; {} for a file written elsewhere or before the field.
  nlohmann::json provenance = nlohmann::json::object();
};

/// A set of demos with a shared spec.
struct DemoSet {
  DemoSetSpec spec;
  std::vector<Demo> demos;
  /// What generating the set found worth saying (the experts' success rates), for the command
  /// that made it to print; not written to demo files.
  std::vector<std::string> notes;

  /// Indices of the demos in `split`, in file order.
  std::vector<int> indices(const std::string& split) const;
  /// Checks every demo against the spec (shapes, finiteness, split names); throws an Error
  /// naming `source`, the episode and the field.
  void validate(const std::string& source) const;
};

}  // namespace itorl::core
