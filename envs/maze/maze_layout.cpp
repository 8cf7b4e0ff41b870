#include "envs/maze/maze_layout.h"

#include <algorithm>
#include <cmath>
#include <queue>

#include "core/error.h"
#include "core/rng.h"

namespace itorl::envs {

bool MazeLayout::is_center(int c) const {
  const int cx = c % cells_, cy = c / cells_, m = cells_ / 2;
  return (cx == m - 1 || cx == m) && (cy == m - 1 || cy == m);
}

int MazeLayout::cell_at(const Eigen::Vector2d& p) const {
  const auto index = [&](double v) {
    return std::clamp(static_cast<int>(std::floor((v + half_extent()) / cell_size_)), 0,
                      cells_ - 1);
  };
  return cell(index(p.x()), index(p.y()));
}

bool MazeLayout::clear_of_walls(const Eigen::Vector2d& p, double margin) const {
  const double h = half_extent() - margin;
  if (!(std::abs(p.x()) < h && std::abs(p.y()) < h)) return false;  // outside, or NaN
  for (const Segment& w : walls_) {
    const Eigen::Vector2d d = w.b - w.a;
    const double t = std::clamp((p - w.a).dot(d) / d.squaredNorm(), 0.0, 1.0);
    if ((w.a + t * d - p).norm() < margin) return false;
  }
  return true;
}

Eigen::Vector2d MazeLayout::cell_center(int c) const {
  return {-half_extent() + (c % cells_ + 0.5) * cell_size_,
          -half_extent() + (c / cells_ + 0.5) * cell_size_};
}

std::vector<int> MazeLayout::neighbours(int c) const {
  std::vector<int> out;
  const int cx = c % cells_, cy = c / cells_;
  if (cx + 1 < cells_ && open_east(c)) out.push_back(c + 1);
  if (cx > 0 && open_east(c - 1)) out.push_back(c - 1);
  if (cy + 1 < cells_ && open_north(c)) out.push_back(c + cells_);
  if (cy > 0 && open_north(c - cells_)) out.push_back(c - cells_);
  return out;
}

MazeLayout MazeLayout::generate(uint64_t seed, int cells, double cell_size) {
  if (cells < 4 || cells % 2 != 0)
    throw core::Error("", "maze.cells",
                      "must be even and at least 4, got " + std::to_string(cells));
  if (!(cell_size > 0)) throw core::Error("", "maze.cell_size", "must be positive");
  MazeLayout m;
  m.seed_ = seed;
  m.cells_ = cells;
  m.cell_size_ = cell_size;
  m.east_.assign(static_cast<size_t>(cells * cells), 0);
  m.north_.assign(static_cast<size_t>(cells * cells), 0);

  // The centre square: four cells joined by four passages, visited from the start.
  const int h = cells / 2;
  const int sw = m.cell(h - 1, h - 1), se = m.cell(h, h - 1), nw = m.cell(h - 1, h),
            ne = m.cell(h, h);
  m.east_[sw] = m.east_[nw] = 1;
  m.north_[sw] = m.north_[se] = 1;
  std::vector<uint8_t> visited(static_cast<size_t>(cells * cells), 0);
  std::vector<int> stack{sw, se, nw, ne};
  for (int c : stack) visited[static_cast<size_t>(c)] = 1;
  core::Rng rng(seed);
  rng.shuffle(stack);

  // Randomized depth-first search: from the top of the stack carve into a random unvisited
  // neighbour; each cell outside the square is carved into exactly once, so those passages form
  // a tree hanging from the square.
  while (!stack.empty()) {
    const int c = stack.back();
    const int cx = c % cells, cy = c / cells;
    int options[4];
    int n = 0;
    if (cx + 1 < cells && !visited[static_cast<size_t>(c + 1)]) options[n++] = c + 1;
    if (cx > 0 && !visited[static_cast<size_t>(c - 1)]) options[n++] = c - 1;
    if (cy + 1 < cells && !visited[static_cast<size_t>(c + cells)]) options[n++] = c + cells;
    if (cy > 0 && !visited[static_cast<size_t>(c - cells)]) options[n++] = c - cells;
    if (n == 0) {
      stack.pop_back();
      continue;
    }
    const int next = options[rng.below(static_cast<uint64_t>(n))];
    if (next == c + 1) m.east_[static_cast<size_t>(c)] = 1;
    if (next == c - 1) m.east_[static_cast<size_t>(next)] = 1;
    if (next == c + cells) m.north_[static_cast<size_t>(c)] = 1;
    if (next == c - cells) m.north_[static_cast<size_t>(next)] = 1;
    visited[static_cast<size_t>(next)] = 1;
    stack.push_back(next);
  }
  m.build_walls();
  return m;
}

void MazeLayout::build_walls() {
  walls_.clear();
  const double h = half_extent(), s = cell_size_;
  // Vertical lines x = -h + i·s, i = 0..cells: the edge west of column i is closed where there is
  // no passage (always on the border). Runs of closed edges become one segment.
  for (int i = 0; i <= cells_; ++i) {
    int run_start = -1;
    for (int j = 0; j <= cells_; ++j) {
      const bool closed = j < cells_ && (i == 0 || i == cells_ || !open_east(cell(i - 1, j)));
      if (closed && run_start < 0) run_start = j;
      if (!closed && run_start >= 0) {
        walls_.push_back({{-h + i * s, -h + run_start * s}, {-h + i * s, -h + j * s}});
        run_start = -1;
      }
    }
  }
  for (int j = 0; j <= cells_; ++j) {
    int run_start = -1;
    for (int i = 0; i <= cells_; ++i) {
      const bool closed = i < cells_ && (j == 0 || j == cells_ || !open_north(cell(i, j - 1)));
      if (closed && run_start < 0) run_start = i;
      if (!closed && run_start >= 0) {
        walls_.push_back({{-h + run_start * s, -h + j * s}, {-h + i * s, -h + j * s}});
        run_start = -1;
      }
    }
  }
}

std::vector<int> MazeLayout::distances(int from) const {
  std::vector<int> d(static_cast<size_t>(cell_count()), -1);
  std::queue<int> queue;
  d[static_cast<size_t>(from)] = 0;
  queue.push(from);
  while (!queue.empty()) {
    const int c = queue.front();
    queue.pop();
    for (int n : neighbours(c))
      if (d[static_cast<size_t>(n)] < 0) {
        d[static_cast<size_t>(n)] = d[static_cast<size_t>(c)] + 1;
        queue.push(n);
      }
  }
  return d;
}

std::vector<int> MazeLayout::path(int from, int to) const {
  // Walk down the distance field from `to`'s side: BFS from `to`, then greedy from `from`.
  const std::vector<int> d = distances(to);
  if (d[static_cast<size_t>(from)] < 0) return {};
  std::vector<int> out{from};
  int c = from;
  while (c != to) {
    for (int n : neighbours(c))
      if (d[static_cast<size_t>(n)] == d[static_cast<size_t>(c)] - 1) {
        c = n;
        break;
      }
    out.push_back(c);
  }
  return out;
}

std::vector<float> MazeLayout::passage_bits() const {
  std::vector<float> bits;
  bits.reserve(static_cast<size_t>(2 * cell_count()));
  for (int c = 0; c < cell_count(); ++c) {
    bits.push_back(open_east(c) ? 1.0f : 0.0f);
    bits.push_back(open_north(c) ? 1.0f : 0.0f);
  }
  return bits;
}

}  // namespace itorl::envs
