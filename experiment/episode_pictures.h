#pragma once
// The pictures of a trained agent's episode (`itorl render --run`, the TensorBoard images of
// `itorl train`, `itorl report`): its path against the demo, and its attention map (paper
// Fig. 6(b)), as PNG or SVG.

#include <string>
#include <vector>

#include "core/canvas.h"

#include "core/demo.h"
#include "envs/task_suite.h"

namespace itorl::models {
class Actor;
class ActionBounds;
}  // namespace itorl::models
namespace itorl::algos {
struct EvalOptions;
}  // namespace itorl::algos

namespace itorl::experiment {

/// What draw_episode saw: the episode's end, and the attention map's size when one was drawn.
struct EpisodeDrawing {
  bool success = false;  // reached the goal
  std::string
      outcome;  // "success", the env's failure word (the maze's "dead"), "timed out", "ended"
  int steps = 0;
  std::string summary;  // Env::summary() at the end
  bool attention = false;
  Eigen::Index attention_rows = 0, attention_cols = 0;
};

/// Runs `actor` (deterministic, in `bounds`: algos::policy_bounds) on `demo`'s task from `seed` and
/// saves the picture of its path against the demo (`title` + its outcome) to `out`, and with
/// `attention_out` the attention map (rows agent steps, columns demo steps). An actor without
/// attention: the path alone, no map (a warning on stderr naming `attention_required`, if that
/// is not empty). `start`: where the episode starts (algos::episode_start; empty: the demo's
/// start).
EpisodeDrawing draw_episode(models::Actor& actor, const models::ActionBounds& bounds,
                            const envs::TaskSuite& suite, const core::Demo& demo, uint64_t seed,
                            const std::string& title, const std::string& attention_title, int size,
                            const std::string& out, const std::string& attention_out = "",
                            const std::string& attention_required = "",
                            const std::vector<double>& start = {});

/// Episode `episode` of itorl eval on `demo`, drawn as draw_episode draws it: its world from
/// eval.seed + episode, its start moved as evaluate() moves it (algos::episode_start).
EpisodeDrawing draw_eval_episode(models::Actor& actor, const models::ActionBounds& bounds,
                                 const envs::TaskSuite& suite, const core::Demo& demo,
                                 const algos::EvalOptions& eval, int episode,
                                 const std::string& title, const std::string& attention_title,
                                 int size, const std::string& out,
                                 const std::string& attention_out = "");

/// One of itorl eval's episodes that a picture shows: its number j in the split's evaluation
/// (world from eval.seed + j), its demo's place in the split, and the demo.
struct EvalEpisode {
  int episode = 0;
  int place = 0;
  const core::Demo* demo = nullptr;
};

/// `count` of the episodes itorl eval runs on split `split` of `demos` (at most `episodes` of
/// them, algos::spread_evenly), spread evenly over them: the same every time, and a fair sample
/// of the evaluation rather than its first few. `evaluated` (if given) gets how many it runs.
std::vector<EvalEpisode> shown_eval_episodes(const core::DemoSet& demos, const std::string& split,
                                             int episodes, int count, int* evaluated = nullptr);

/// The attention map of `values` (rows agent steps, columns demo steps) with ticks and its
/// colour scale, saved as PNG or SVG.
void draw_attention(const core::MatrixRF& values, const std::string& title, const std::string& out);

/// A picture grid of episodes: `panels` (PNG files) in rows of `columns`, each with its caption
/// below it in its colour, `title` above them all; saved as PNG or SVG.
void save_grid(const std::vector<std::string>& panels, const std::vector<std::string>& captions,
               const std::vector<core::Color>& colors, int columns, const std::string& title,
               const std::string& out);

}  // namespace itorl::experiment
