#include "leaf_probe/geometry/column_grid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>
#include <utility>
#include <vector>

namespace leaf_probe {
namespace {

std::vector<Eigen::Vector3f> randomPoints(size_t n, const Eigen::Vector3f& extent, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<Eigen::Vector3f> points(n);
  for (auto& p : points) p = Eigen::Vector3f(u(rng), u(rng), u(rng)).cwiseProduct(extent) - 0.5f * extent;
  return points;
}

/// The ids within radius of q, by brute force.
std::set<int> bruteWithin(const std::vector<Eigen::Vector3f>& points, const std::vector<int>& ids,
                          const Eigen::Vector3f& q, double radius) {
  std::set<int> found;
  const float r2 = static_cast<float>(radius * radius);
  for (size_t k = 0; k < points.size(); ++k) {
    if ((points[k] - q).squaredNorm() <= r2) found.insert(ids.empty() ? static_cast<int>(k) : ids[k]);
  }
  return found;
}

std::set<int> gridWithin(const ColumnGrid& grid, const Eigen::Vector3f& q, double radius) {
  std::set<int> found;
  grid.forEachWithin(q, radius, [&](int id, float d2) {
    EXPECT_LE(d2, static_cast<float>(radius * radius));
    EXPECT_TRUE(found.insert(id).second) << "id " << id << " visited twice";
  });
  return found;
}

TEST(ColumnGrid, RadiusQueriesFindWhatABruteForceFinds) {
  const auto points = randomPoints(20000, {0.3f, 0.2f, 0.1f}, 1);
  const ColumnGrid grid(points, {}, 0.005f);
  EXPECT_EQ(grid.size(), points.size());
  EXPECT_FLOAT_EQ(grid.cell(), 0.005f);
  size_t total = 0;
  for (const auto& q : randomPoints(200, {0.4f, 0.3f, 0.2f}, 2)) {  // some queries outside the points' box
    for (const double r : {0.003, 0.005, 0.02}) {
      const std::set<int> expected = bruteWithin(points, {}, q, r);
      EXPECT_EQ(gridWithin(grid, q, r), expected);
      total += expected.size();
    }
  }
  EXPECT_GT(total, 3000u);  // they did find points (a quarter of the queries lie in the points' box)
}

TEST(ColumnGrid, ASubsetIsReportedByItsIds) {
  const auto points = randomPoints(800, {0.1f, 0.1f, 0.1f}, 3);
  std::vector<int> ids(points.size());
  for (size_t k = 0; k < ids.size(); ++k) ids[k] = static_cast<int>(1000 + 3 * k);
  const ColumnGrid grid(points, ids, 0.01f);
  for (const auto& q : randomPoints(50, {0.1f, 0.1f, 0.1f}, 4)) {
    EXPECT_EQ(gridWithin(grid, q, 0.015), bruteWithin(points, ids, q, 0.015));
  }
  // The slots hold every point once, column by column with z cells ascending inside a column.
  std::multiset<int> slots;
  for (size_t s = 0; s < grid.size(); ++s) {
    slots.insert(grid.id(s));
    const size_t k = static_cast<size_t>((grid.id(s) - 1000) / 3);
    EXPECT_EQ(grid.position(s), points[k]);
    if (s > 0 && grid.cellOf(grid.position(s).x()) == grid.cellOf(grid.position(s - 1).x()) &&
        grid.cellOf(grid.position(s).y()) == grid.cellOf(grid.position(s - 1).y())) {
      EXPECT_GE(grid.cellOf(grid.position(s).z()), grid.cellOf(grid.position(s - 1).z())) << "z order in a column";
    }
  }
  EXPECT_EQ(slots, std::multiset<int>(ids.begin(), ids.end()));
}

TEST(ColumnGrid, NearQueriesVisitTheCellsWithinReach) {
  const auto points = randomPoints(3000, {0.2f, 0.2f, 0.05f}, 5);
  const ColumnGrid grid(points, {}, 0.004f);
  for (const auto& q : randomPoints(100, {0.2f, 0.2f, 0.05f}, 6)) {
    for (const int reach : {0, 1, 3}) {
      std::set<int> expected;
      for (size_t k = 0; k < points.size(); ++k) {
        bool within = true;
        for (int a = 0; a < 3; ++a) within &= std::abs(grid.cellOf(points[k][a]) - grid.cellOf(q[a])) <= reach;
        if (within) expected.insert(static_cast<int>(k));
      }
      std::set<int> found;
      grid.forEachNear(q, reach, [&](int id, float d2) {
        EXPECT_FLOAT_EQ(d2, (points[static_cast<size_t>(id)] - q).squaredNorm());
        found.insert(id);
      });
      EXPECT_EQ(found, expected) << "reach " << reach;
    }
  }
}

TEST(ColumnGrid, ASparseCloudOverALargeBoxGetsLargerCellsAndStaysExact) {
  // 200 points over 100 m x 100 m at 1 mm would need 10^10 columns.
  const auto points = randomPoints(200, {100.0f, 100.0f, 1.0f}, 7);
  const ColumnGrid grid(points, {}, 0.001f);
  EXPECT_GT(grid.cell(), 0.05f);
  for (const auto& q : randomPoints(100, {100.0f, 100.0f, 1.0f}, 8)) {
    EXPECT_EQ(gridWithin(grid, q, 8.0), bruteWithin(points, {}, q, 8.0));
  }
}

TEST(ColumnGrid, AnEmptyGridFindsNothing) {
  const ColumnGrid grid({}, {}, 0.01f);
  EXPECT_TRUE(grid.empty());
  size_t visits = 0;
  grid.forEachWithin(Eigen::Vector3f::Zero(), 1.0, [&](int, float) { ++visits; });
  grid.forEachNear(Eigen::Vector3f::Zero(), 5, [&](int, float) { ++visits; });
  EXPECT_EQ(visits, 0u);
}

}  // namespace
}  // namespace leaf_probe
