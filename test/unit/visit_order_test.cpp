#include "leaf_probe/probing/visit_order.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <numeric>
#include <random>

namespace leaf_probe {
namespace {

/// Euclidean costs between points; `start` is where the tour begins.
VisitProblem euclidean(const std::vector<Eigen::Vector2d>& points, const Eigen::Vector2d& start) {
  VisitProblem p;
  const size_t n = points.size();
  p.between.resize(n, n);
  for (size_t i = 0; i < n; ++i) {
    p.from_start.push_back((points[i] - start).norm());
    for (size_t j = 0; j < n; ++j) p.between(i, j) = (points[i] - points[j]).norm();
  }
  return p;
}

double bruteForceOptimum(const VisitProblem& p, std::vector<size_t> order) {
  std::sort(order.begin(), order.end());
  double best = std::numeric_limits<double>::infinity();
  do {
    best = std::min(best, tourCost(p, order));
  } while (std::next_permutation(order.begin(), order.end()));
  return best;
}

bool isPermutationOf(std::vector<size_t> order, size_t n) {
  std::sort(order.begin(), order.end());
  std::vector<size_t> expected(n);
  std::iota(expected.begin(), expected.end(), 0);
  return order == expected;
}

TEST(VisitOrder, PointsOnALineAreVisitedInSequenceFromTheStart) {
  std::vector<Eigen::Vector2d> points;
  const std::vector<double> xs = {0.7, 0.1, 0.5, 0.9, 0.3, 0.2, 0.8, 0.4, 0.6};
  for (double x : xs) points.emplace_back(x, 0.0);
  auto tour = planVisitOrder(euclidean(points, {0.0, 0.0}));
  ASSERT_TRUE(tour.ok()) << tour.error();
  std::vector<double> visited;
  for (size_t i : tour->order) visited.push_back(xs[i]);
  EXPECT_TRUE(std::is_sorted(visited.begin(), visited.end()));
  EXPECT_NEAR(tour->cost, 0.9, 1e-12);
  EXPECT_TRUE(tour->converged);
  EXPECT_TRUE(tour->skipped.empty());
}

TEST(VisitOrder, LocalSearchFixesANearestNeighbourTrap) {
  // From the start at 0, the nearest target is +1; greedy then runs to +2, +3 and back to -1.5 (cost 1+1+1+4.5 =
  // 7.5). Visiting -1.5 first then +1..+3 costs 1.5+2.5+1+1 = 6; optimal.
  std::vector<Eigen::Vector2d> points = {{1.0, 0.0}, {2.0, 0.0}, {3.0, 0.0}, {-1.5, 0.0}};
  const VisitProblem p = euclidean(points, {0.0, 0.0});
  auto tour = planVisitOrder(p);
  ASSERT_TRUE(tour.ok());
  EXPECT_NEAR(tour->nearest_neighbour_cost, 7.5, 1e-12);
  EXPECT_NEAR(tour->cost, 6.0, 1e-12);
  EXPECT_EQ(tour->order, (std::vector<size_t>{3, 0, 1, 2}));
  EXPECT_GT(tour->improvements, 0);
}

TEST(VisitOrder, MatchesTheBruteForceOptimumOnSmallRandomInstances) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int optimal = 0;
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<Eigen::Vector2d> points;
    for (int i = 0; i < 7; ++i) points.emplace_back(u(rng), u(rng));
    const VisitProblem p = euclidean(points, {u(rng), u(rng)});
    auto tour = planVisitOrder(p);
    ASSERT_TRUE(tour.ok());
    ASSERT_TRUE(isPermutationOf(tour->order, 7));
    EXPECT_NEAR(tour->cost, tourCost(p, tour->order), 1e-12);
    EXPECT_LE(tour->cost, tour->nearest_neighbour_cost + 1e-12);
    const double best = bruteForceOptimum(p, tour->order);
    EXPECT_LE(tour->cost, 1.10 * best) << "trial " << trial;
    if (tour->cost <= best + 1e-9) ++optimal;
  }
  // 2-opt + Or-opt is a local search; on 7 targets it finds the optimum nearly always.
  EXPECT_GE(optimal, 34);
}

TEST(VisitOrder, FixedEndIsHonoured) {
  // Targets at 1 and 2 on a line, start at 0, end at 0: either order costs 4; with the end at 3 only 1 -> 2 is 3.
  std::vector<Eigen::Vector2d> points = {{2.0, 0.0}, {1.0, 0.0}};
  VisitProblem p = euclidean(points, {0.0, 0.0});
  p.to_end = {1.0, 2.0};  // end at x = 3
  auto tour = planVisitOrder(p);
  ASSERT_TRUE(tour.ok());
  EXPECT_EQ(tour->order, (std::vector<size_t>{1, 0}));
  EXPECT_NEAR(tour->cost, 3.0, 1e-12);
}

TEST(VisitOrder, UnreachableTargetsAreSkippedAndReported) {
  std::vector<Eigen::Vector2d> points = {{1.0, 0.0}, {2.0, 0.0}, {3.0, 0.0}};
  VisitProblem p = euclidean(points, {0.0, 0.0});
  p.from_start[1] = std::numeric_limits<double>::infinity();
  p.between(0, 2) = std::numeric_limits<double>::quiet_NaN();  // no estimate: penalised, not fatal
  auto tour = planVisitOrder(p);
  ASSERT_TRUE(tour.ok());
  EXPECT_EQ(tour->skipped, (std::vector<size_t>{1}));
  EXPECT_EQ(tour->order, (std::vector<size_t>{2, 0}));  // 3 + 2 beats 1 + penalty
  EXPECT_NEAR(tour->cost, 5.0, 1e-12);
}

TEST(VisitOrder, ZeroTimeLimitReturnsTheNearestNeighbourTour) {
  std::vector<Eigen::Vector2d> points = {{1.0, 0.0}, {2.0, 0.0}, {3.0, 0.0}, {-1.5, 0.0}};
  VisitOrderConfig config;
  config.time_limit_ms = 0.0;
  auto tour = planVisitOrder(euclidean(points, {0.0, 0.0}), config);
  ASSERT_TRUE(tour.ok());
  EXPECT_EQ(tour->order, (std::vector<size_t>{0, 1, 2, 3}));
  EXPECT_NEAR(tour->cost, 7.5, 1e-12);
  EXPECT_FALSE(tour->converged);
  EXPECT_EQ(tour->improvements, 0);
}

TEST(VisitOrder, LargeInstanceUnderATightLimitStillGivesAValidTourNoWorseThanGreedy) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < 300; ++i) points.emplace_back(u(rng), u(rng));
  const VisitProblem p = euclidean(points, {0.5, 0.5});
  VisitOrderConfig config;
  config.time_limit_ms = 1.0;
  auto tour = planVisitOrder(p, config);
  ASSERT_TRUE(tour.ok());
  EXPECT_TRUE(isPermutationOf(tour->order, 300));
  EXPECT_LE(tour->cost, tour->nearest_neighbour_cost);
  EXPECT_NEAR(tour->cost, tourCost(p, tour->order), 1e-9);
}

TEST(VisitOrder, MalformedInputIsAnError) {
  VisitProblem p;
  p.from_start = {1.0, 2.0};
  p.between = Eigen::MatrixXd::Zero(3, 3);
  EXPECT_FALSE(planVisitOrder(p).ok());
  p.between = Eigen::MatrixXd::Zero(2, 2);
  p.to_end = {1.0};
  EXPECT_FALSE(planVisitOrder(p).ok());
  p.to_end.clear();
  VisitOrderConfig config;
  config.time_limit_ms = -1.0;
  EXPECT_FALSE(planVisitOrder(p, config).ok());
  EXPECT_TRUE(planVisitOrder(VisitProblem{}).ok());  // nothing to visit
}

TEST(VisitOrder, OrderNames) {
  EXPECT_EQ(*visitOrderFromString("paper"), VisitOrderKind::kPaper);
  EXPECT_EQ(*visitOrderFromString("shortest"), VisitOrderKind::kShortest);
  EXPECT_FALSE(visitOrderFromString("fastest").ok());
  EXPECT_STREQ(toString(VisitOrderKind::kShortest), "shortest");
}

}  // namespace
}  // namespace leaf_probe
