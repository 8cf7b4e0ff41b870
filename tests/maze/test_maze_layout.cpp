#include <gtest/gtest.h>

#include "envs/maze/maze_layout.h"

using itorl::envs::MazeLayout;

namespace {
int open_passages(const MazeLayout& m) {
  int n = 0;
  for (int c = 0; c < m.cell_count(); ++c) n += m.open_east(c) + m.open_north(c);
  return n;
}
}  // namespace

TEST(MazeLayout, EveryCellReachableAndPassagesFormATreeOutsideTheCentre) {
  for (uint64_t seed = 0; seed < 300; ++seed) {
    const MazeLayout m = MazeLayout::generate(seed);
    const auto d = m.distances(m.cell(5, 5));
    for (int c = 0; c < m.cell_count(); ++c)
      ASSERT_GE(d[static_cast<size_t>(c)], 0) << "seed " << seed;
    // The centre square has its 4 internal passages; contracting it to one node leaves
    // cells² - 3 nodes, which a tree joins with cells² - 4 passages: cells² in all.
    ASSERT_EQ(open_passages(m), m.cell_count()) << "seed " << seed;
    EXPECT_TRUE(m.open_east(m.cell(5, 5)) && m.open_east(m.cell(5, 6)));
    EXPECT_TRUE(m.open_north(m.cell(5, 5)) && m.open_north(m.cell(6, 5)));
  }
}

TEST(MazeLayout, SmallerGridsAreTreesToo) {
  for (int cells : {4, 6, 8}) {
    const MazeLayout m = MazeLayout::generate(3, cells, 1.0);
    EXPECT_EQ(open_passages(m), m.cell_count());
    EXPECT_DOUBLE_EQ(m.half_extent(), cells / 2.0);
  }
}

TEST(MazeLayout, SameSeedSameMazeOtherSeedOtherMaze) {
  const MazeLayout a = MazeLayout::generate(17), b = MazeLayout::generate(17),
                   c = MazeLayout::generate(18);
  EXPECT_EQ(a.passage_bits(), b.passage_bits());
  EXPECT_NE(a.passage_bits(), c.passage_bits());
  ASSERT_EQ(a.walls().size(), b.walls().size());
}

TEST(MazeLayout, BorderIsClosedAndWallsAreMerged) {
  const MazeLayout m = MazeLayout::generate(5);
  for (int i = 0; i < 12; ++i) {
    EXPECT_FALSE(m.open_east(m.cell(11, i)));
    EXPECT_FALSE(m.open_north(m.cell(i, 11)));
  }
  double length = 0;
  for (const auto& w : m.walls()) length += (w.b - w.a).norm();
  // Every closed unit edge is covered once: border 4·24, interior (2·12·11 - (144 - 4)) edges of 2.
  EXPECT_DOUBLE_EQ(length, 4 * 24.0 + (2 * 12 * 11 - 144) * 2.0);
  EXPECT_LT(m.walls().size(), 120u);  // merged: fewer segments than closed edges (124 + border)
}

TEST(MazeLayout, PathIsTheUniqueShortestPath) {
  const MazeLayout m = MazeLayout::generate(9);
  const int from = m.cell(0, 0), to = m.cell(11, 11);
  const auto path = m.path(from, to);
  ASSERT_GE(path.size(), 2u);
  EXPECT_EQ(path.front(), from);
  EXPECT_EQ(path.back(), to);
  EXPECT_EQ(static_cast<int>(path.size()) - 1, m.distances(from)[static_cast<size_t>(to)]);
  for (size_t i = 1; i < path.size(); ++i) {
    const auto n = m.neighbours(path[i - 1]);
    EXPECT_NE(std::find(n.begin(), n.end(), path[i]), n.end());
  }
}

TEST(MazeLayout, CellLookup) {
  const MazeLayout m = MazeLayout::generate(1);
  EXPECT_EQ(m.cell_at({-11.5, -11.5}), m.cell(0, 0));
  EXPECT_EQ(m.cell_at({0.5, 0.5}), m.cell(6, 6));
  EXPECT_TRUE(m.is_center(m.cell(5, 6)));
  EXPECT_FALSE(m.is_center(m.cell(4, 6)));
  EXPECT_EQ(m.cell_center(m.cell(6, 6)), Eigen::Vector2d(1, 1));
}
