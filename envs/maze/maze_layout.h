#pragma once
// envs::MazeLayout: the immutable description of one demo-navigation maze (paper App. D.1).
//
// The world is [-h, h]² with h = cells·cell_size/2 (defaults: 12 × 12 cells of 2 × 2, h = 12),
// carved by a randomized depth-first search. The four cells around the centre (0, 0) are joined
// into one open square where episodes start; outside it the passages form a tree, so every cell
// is reachable and the path between two cells is unique.

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

namespace itorl::envs {

/// A wall: the segment from a to b.
struct Segment {
  Eigen::Vector2d a, b;
};

/// A maze layout. Immutable after generate(): share one between many envs (shared_ptr<const>).
class MazeLayout {
 public:
  /// Carves a maze of cells × cells cells (cells even, >= 4) of side cell_size from `seed`.
  static MazeLayout generate(uint64_t seed, int cells = 12, double cell_size = 2.0);

  uint64_t seed() const { return seed_; }
  int cells() const { return cells_; }
  double cell_size() const { return cell_size_; }
  /// Half the side of the world: positions lie in [-half_extent, half_extent]².
  double half_extent() const { return cells_ * cell_size_ / 2; }
  int cell_count() const { return cells_ * cells_; }
  /// Index of the cell at column cx, row cy (0, 0 is the lower-left).
  int cell(int cx, int cy) const { return cy * cells_ + cx; }
  /// The cell containing `p` (clamped to the grid).
  int cell_at(const Eigen::Vector2d& p) const;
  Eigen::Vector2d cell_center(int cell) const;
  /// True if one of the four centre cells (the open start square).
  bool is_center(int cell) const;

  /// True if a passage joins `cell` and its east (x + 1) neighbour; false on the border.
  bool open_east(int cell) const { return east_[static_cast<size_t>(cell)] != 0; }
  /// True if a passage joins `cell` and its north (y + 1) neighbour; false on the border.
  bool open_north(int cell) const { return north_[static_cast<size_t>(cell)] != 0; }
  /// The cells joined to `cell` by a passage.
  std::vector<int> neighbours(int cell) const;
  /// The cells of the unique shortest path from `from` to `to`, both included (BFS).
  std::vector<int> path(int from, int to) const;
  /// Number of passages on the shortest path from `from` to every cell (BFS).
  std::vector<int> distances(int from) const;

  /// The walls, collinear neighbours merged into one segment (the border included).
  const std::vector<Segment>& walls() const { return walls_; }
  /// True if `p` lies inside the world and at least `margin` from every wall (the border
  /// included). Walls have no thickness: the margin says how near one a point counts as on it.
  bool clear_of_walls(const Eigen::Vector2d& p, double margin) const;
  /// 2 values per cell, east passage then north passage (1 open, 0 closed): (2·cells²).
  std::vector<float> passage_bits() const;

 private:
  void build_walls();

  uint64_t seed_ = 0;
  int cells_ = 0;
  double cell_size_ = 0;
  std::vector<uint8_t> east_, north_;  // (cells²) passage flags
  std::vector<Segment> walls_;
};

}  // namespace itorl::envs
