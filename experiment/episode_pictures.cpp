#include "experiment/episode_pictures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "algos/evaluator.h"
#include "algos/policy.h"
#include "core/canvas.h"
#include "core/error.h"
#include "core/line_plot.h"
#include "experiment/picture.h"

namespace itorl::experiment {

// Paper Fig. 6(b): rows are agent steps (0 at the top), columns demo steps, coloured by weight,
// with tick numbers on both axes and the colour scale beside.
void draw_attention(const core::MatrixRF& values, const std::string& title,
                    const std::string& out) {
  const double W = 680, H = 620;
  core::Canvas c(static_cast<int>(W), static_cast<int>(H), {0, 0, W, H});
  c.clear();
  const core::Box box{70, 60, W - 120, H - 60};
  c.heatmap(values, box);
  c.rect(box, {0, 0, 0, 0}, core::colors::kBlack);
  const auto rows = values.rows(), cols = values.cols();
  const double cw = (box.x1 - box.x0) / static_cast<double>(cols);
  const double ch = (box.y1 - box.y0) / static_cast<double>(rows);
  const auto ticks = [](Eigen::Index n) {
    std::vector<double> t =
        n > 1 ? core::nice_ticks(0, static_cast<double>(n - 1), 8) : std::vector<double>{0};
    std::vector<int> kept;
    for (double v : t)
      if (v >= 0 && v <= static_cast<double>(n - 1) && v == std::floor(v))
        kept.push_back(static_cast<int>(v));
    return kept;
  };
  for (int j : ticks(cols)) {
    const double x = box.x0 + (j + 0.5) * cw;
    c.line({x, box.y0}, {x, box.y0 - 5}, core::colors::kBlack);
    c.text({x - 6, box.y0 - 18}, std::to_string(j), 11);
  }
  for (int i : ticks(rows)) {
    const double y = box.y1 - (i + 0.5) * ch;
    c.line({box.x0, y}, {box.x0 - 5, y}, core::colors::kBlack);
    c.text({box.x0 - 30, y - 4}, std::to_string(i), 11);
  }
  c.text({(box.x0 + box.x1) / 2 - 30, 15}, "demo step", 12);
  c.text({5, box.y1 + 12}, "agent step", 12);
  c.text_fitted({box.x0, H - 25}, title, 13, W - box.x0 - 10);
  // The colour scale: the weights' range, lowest at the bottom.
  const double lo = values.minCoeff(), hi = values.maxCoeff();
  const double bx0 = W - 95, bx1 = W - 75;
  const int bands = 64;
  for (int k = 0; k < bands; ++k) {
    const double y0 = box.y0 + (box.y1 - box.y0) * k / bands;
    c.rect({bx0, y0, bx1, y0 + (box.y1 - box.y0) / bands + 0.5}, core::viridis((k + 0.5) / bands));
  }
  c.rect({bx0, box.y0, bx1, box.y1}, {0, 0, 0, 0}, core::colors::kBlack);
  char label[32];
  for (const double t : {0.0, 0.5, 1.0}) {
    std::snprintf(label, sizeof label, "%.3g", lo + t * (hi - lo));
    c.text({bx1 + 4, box.y0 + t * (box.y1 - box.y0) - 4}, label, 11);
  }
  c.text({bx0 - 10, box.y1 + 12}, "weight", 11);
  c.save(out);
}

EpisodeDrawing draw_episode(models::Actor& actor, const models::ActionBounds& bounds,
                            const envs::TaskSuite& suite, const core::Demo& demo, uint64_t seed,
                            const std::string& title, const std::string& attention_title, int size,
                            const std::string& out, const std::string& attention_out,
                            const std::string& attention_required,
                            const std::vector<double>& start) {
  auto env = suite.make_env();
  envs::Task task;
  task.info = demo.task;
  task.demo = &demo;
  task.start = start;
  core::MatrixRF obs = env->reset(task, seed).transpose();
  algos::DemoPolicy policy(actor, bounds);
  policy.set_demos({&demo});
  core::MatrixRF path;
  append_features(*env, path);
  std::vector<torch::Tensor> rows;
  envs::StepResult last;
  bool attention = !attention_out.empty();
  do {
    // Attention asked for always: the path itorl eval acts on (its attention diagnostic), so a
    // picture's outcome is its episode's there.
    torch::Tensor w;
    const core::MatrixRF a = policy.act(obs, true, &w);
    if (attention && !w.defined()) {  // an architecture without attention: the path only
      if (!attention_required.empty())
        std::fprintf(stderr,
                     "itorl: warning: %s has no attention to draw: the episode's path only, no "
                     "attention map\n",
                     attention_required.c_str());
      attention = false;
    }
    if (attention) rows.push_back(w.squeeze(0).narrow(0, 0, demo.length()));
    last = env->step(a.row(0).transpose());
    obs = last.observation.transpose();
    append_features(*env, path);
  } while (!last.terminated && !last.truncated);

  EpisodeDrawing drawn;
  drawn.success = last.info.success;
  drawn.outcome = last.info.success  ? "success"
                  : last.info.failed ? env->spec().failure
                  : last.truncated   ? "timed out"
                                     : "ended";
  drawn.steps = env->steps();
  drawn.summary = env->summary();
  save_picture(suite, *env, demo, path,
               title + ": " + drawn.outcome + " after " + std::to_string(drawn.steps) + " steps",
               size, out);
  if (attention) {
    // Paper Fig. 6(b): rows are agent steps, columns demo steps; the last layer, mean over heads.
    const torch::Tensor m = torch::stack(rows).contiguous();
    core::MatrixRF values(m.size(0), m.size(1));
    std::copy(m.data_ptr<float>(), m.data_ptr<float>() + m.numel(), values.data());
    draw_attention(values, attention_title + ": attention, last layer, mean over heads",
                   attention_out);
    drawn.attention = true;
    drawn.attention_rows = values.rows();
    drawn.attention_cols = values.cols();
  }
  return drawn;
}

void save_grid(const std::vector<std::string>& panels, const std::vector<std::string>& captions,
               const std::vector<core::Color>& colors, int columns, const std::string& title,
               const std::string& out) {
  if (panels.empty() || columns < 1) throw core::Error(out, "", "a grid needs panels");
  // Every panel in a cell of the first panel's size (one suite's pictures: all alike).
  const core::Point first = core::png_size(panels[0]);
  const double cell_w = first.x, cell_h = first.y;
  const int n = static_cast<int>(panels.size());
  const int cols = std::min(columns, n), rows = (n + cols - 1) / cols;
  const double pad = 8, caption = 22, head = 34;
  const double W = cols * cell_w + (cols + 1) * pad;
  const double H = head + rows * (cell_h + caption + pad) + pad;
  // World = pixels with y up: row r's cell spans [top - cell_h, top].
  core::Canvas c(static_cast<int>(std::lround(W)), static_cast<int>(std::lround(H)), {0, 0, W, H});
  c.clear();
  c.text_fitted({pad, H - 24}, title, 15, W - 2 * pad);
  for (int i = 0; i < n; ++i) {
    const int r = i / cols, col = i % cols;
    const double x0 = pad + col * (cell_w + pad);
    const double top = H - head - r * (cell_h + caption + pad);
    c.image(panels[static_cast<size_t>(i)], {x0, top - cell_h, x0 + cell_w, top});
    const core::Color color =
        i < static_cast<int>(colors.size()) ? colors[static_cast<size_t>(i)] : core::colors::kBlack;
    if (i < static_cast<int>(captions.size()))
      c.text_fitted({x0 + 2, top - cell_h - 16}, captions[static_cast<size_t>(i)], 13, cell_w - 4,
                    color);
  }
  c.save(out);
}

std::vector<EvalEpisode> shown_eval_episodes(const core::DemoSet& demos, const std::string& split,
                                             int episodes, int count, int* evaluated) {
  const std::vector<int> in = demos.indices(split);
  const std::vector<int> places = algos::spread_evenly(static_cast<int>(in.size()), episodes);
  if (evaluated) *evaluated = static_cast<int>(places.size());
  std::vector<EvalEpisode> out;
  for (const int j : algos::spread_evenly(static_cast<int>(places.size()), count)) {
    const int place = places[static_cast<size_t>(j)];
    out.push_back({j, place, &demos.demos[static_cast<size_t>(in[static_cast<size_t>(place)])]});
  }
  return out;
}

EpisodeDrawing draw_eval_episode(models::Actor& actor, const models::ActionBounds& bounds,
                                 const envs::TaskSuite& suite, const core::Demo& demo,
                                 const algos::EvalOptions& eval, int episode,
                                 const std::string& title, const std::string& attention_title,
                                 int size, const std::string& out,
                                 const std::string& attention_out) {
  const auto j = static_cast<uint64_t>(episode);
  const std::vector<double> start = algos::episode_start(*suite.make_env(), demo, eval, j);
  return draw_episode(actor, bounds, suite, demo, eval.seed + j, title, attention_title, size, out,
                      attention_out, "", start);
}

}  // namespace itorl::experiment
