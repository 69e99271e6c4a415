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

/// Targets with choices at 2-D points: Euclidean costs between every pair of nodes.
ClusteredVisitProblem clusteredEuclidean(const std::vector<std::vector<Eigen::Vector2d>>& targets,
                                         const Eigen::Vector2d& start) {
  ClusteredVisitProblem p;
  std::vector<Eigen::Vector2d> nodes;
  p.first_node.push_back(0);
  for (const auto& choices : targets) {
    nodes.insert(nodes.end(), choices.begin(), choices.end());
    p.first_node.push_back(nodes.size());
  }
  p.between.resize(nodes.size(), nodes.size());
  for (size_t a = 0; a < nodes.size(); ++a) {
    p.from_start.push_back((nodes[a] - start).norm());
    for (size_t b = 0; b < nodes.size(); ++b) p.between(a, b) = (nodes[a] - nodes[b]).norm();
  }
  return p;
}

/// The least cost over every choice of every target for a fixed order, by enumeration.
double bruteForceChoices(const ClusteredVisitProblem& p, const std::vector<size_t>& order,
                         std::vector<size_t>* best_choice) {
  std::vector<size_t> pick(order.size(), 0);
  double best = std::numeric_limits<double>::infinity();
  while (true) {
    std::vector<size_t> nodes;
    for (size_t k = 0; k < order.size(); ++k) nodes.push_back(p.first_node[order[k]] + pick[k]);
    double c = p.from_start[nodes[0]];
    for (size_t k = 1; k < nodes.size(); ++k) c += p.between(nodes[k - 1], nodes[k]);
    if (!p.to_end.empty()) c += p.to_end[nodes.back()];
    if (c < best) {
      best = c;
      if (best_choice) *best_choice = nodes;
    }
    size_t k = 0;
    for (; k < order.size(); ++k) {
      if (++pick[k] < p.first_node[order[k] + 1] - p.first_node[order[k]]) break;
      pick[k] = 0;
    }
    if (k == order.size()) return best;
  }
}

TEST(ClusteredVisitOrder, ChoiceDpMatchesEnumerationForAFixedOrder) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 30; ++trial) {
    std::vector<std::vector<Eigen::Vector2d>> targets(6);
    for (auto& t : targets) {
      const int choices = 1 + static_cast<int>(rng() % 4);
      for (int c = 0; c < choices; ++c) t.emplace_back(u(rng), u(rng));
    }
    ClusteredVisitProblem p = clusteredEuclidean(targets, {u(rng), u(rng)});
    if (trial % 2) {
      for (size_t a = 0; a < p.from_start.size(); ++a) p.to_end.push_back(u(rng));
      for (size_t a = 0; a < p.from_start.size(); ++a)
        p.between(a, (a * 7) % p.from_start.size()) += u(rng);  // asymmetric
    }
    std::vector<size_t> order(6);
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), rng);
    std::vector<size_t> dp_choice, brute_choice;
    const double dp = clusteredTourCost(p, order, &dp_choice);
    const double brute = bruteForceChoices(p, order, &brute_choice);
    EXPECT_NEAR(dp, brute, 1e-12) << "trial " << trial;
    ASSERT_EQ(dp_choice.size(), order.size());
    for (size_t k = 0; k < order.size(); ++k) {
      EXPECT_GE(dp_choice[k], p.first_node[order[k]]);
      EXPECT_LT(dp_choice[k], p.first_node[order[k] + 1]);
    }
    EXPECT_NEAR(bruteForceChoices(p, order, nullptr), dp, 1e-12);
  }
}

TEST(ClusteredVisitOrder, PicksTheBranchThatKeepsTheTourOnOneSide) {
  // Four targets along x, each reachable on two "branches": y = 0, 1 m apart, or y = 5, 2 m apart. The first
  // target's y = 5 choice is a little closer to the start, so choosing greedily stays on y = 5 (2.4 + 3 x 2 = 8.4);
  // the tour on y = 0 costs 2.6 + 3 = 5.6.
  std::vector<std::vector<Eigen::Vector2d>> targets;
  for (int i = 0; i < 4; ++i) targets.push_back({{1.0 + i, 0.0}, {1.0 + 2.0 * i, 5.0}});
  const ClusteredVisitProblem p = clusteredEuclidean(targets, {1.0, 2.6});
  ASSERT_NEAR(p.from_start[1], 2.4, 1e-12);
  ASSERT_NEAR(p.from_start[1] + p.between(1, 3) + p.between(3, 5) + p.between(5, 7), 8.4, 1e-12);
  auto tour = planClusteredVisitOrder(p);
  ASSERT_TRUE(tour.ok()) << tour.error();
  EXPECT_EQ(tour->order, (std::vector<size_t>{0, 1, 2, 3}));
  ASSERT_EQ(tour->choice.size(), 4u);
  for (size_t k = 0; k < 4; ++k) EXPECT_EQ(tour->choice[k], p.first_node[tour->order[k]]) << k;  // y = 0
  EXPECT_NEAR(tour->cost, 2.6 + 3.0, 1e-12);
  EXPECT_NEAR(tour->cost, clusteredTourCost(p, tour->order), 1e-12);
}

TEST(ClusteredVisitOrder, MatchesTheBruteForceOptimumOnSmallRandomInstances) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int optimal = 0;
  constexpr int kTrials = 25;
  for (int trial = 0; trial < kTrials; ++trial) {
    std::vector<std::vector<Eigen::Vector2d>> targets(6);
    for (auto& t : targets) {
      for (int c = 0; c < 3; ++c) t.emplace_back(u(rng), u(rng));
    }
    const ClusteredVisitProblem p = clusteredEuclidean(targets, {u(rng), u(rng)});
    auto tour = planClusteredVisitOrder(p);
    ASSERT_TRUE(tour.ok());
    ASSERT_TRUE(isPermutationOf(tour->order, 6));
    EXPECT_LE(tour->cost, tour->nearest_neighbour_cost + 1e-12);
    std::vector<size_t> order(6);
    std::iota(order.begin(), order.end(), 0);
    double best = std::numeric_limits<double>::infinity();
    do {
      best = std::min(best, clusteredTourCost(p, order));
    } while (std::next_permutation(order.begin(), order.end()));
    EXPECT_GE(tour->cost, best - 1e-12);
    EXPECT_LE(tour->cost, 1.15 * best) << "trial " << trial;
    if (tour->cost <= best + 1e-9) ++optimal;
  }
  EXPECT_GE(optimal, kTrials * 3 / 4);
}

TEST(ClusteredVisitOrder, OneChoiceEachIsThePlainTour) {
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector2d> points;
  std::vector<std::vector<Eigen::Vector2d>> targets;
  for (int i = 0; i < 12; ++i) {
    points.emplace_back(u(rng), u(rng));
    targets.push_back({points.back()});
  }
  const VisitProblem plain = euclidean(points, {0.0, 0.0});
  const ClusteredVisitProblem clustered = clusteredEuclidean(targets, {0.0, 0.0});
  auto a = planVisitOrder(plain);
  auto b = planClusteredVisitOrder(clustered);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->order, b->order);
  EXPECT_NEAR(a->cost, b->cost, 1e-12);
}

TEST(ClusteredVisitOrder, UnreachableTargetsAndChoicesAreSkippedAndTheTimeLimitHolds) {
  std::vector<std::vector<Eigen::Vector2d>> targets = {
      {{1.0, 0.0}, {1.0, 1.0}}, {{2.0, 0.0}}, {{3.0, 0.0}, {3.0, 9.0}}, {}};
  ClusteredVisitProblem p = clusteredEuclidean(targets, {0.0, 0.0});
  p.from_start[2] = std::numeric_limits<double>::infinity();  // target 1: its only choice is unreachable
  p.from_start[4] = std::numeric_limits<double>::infinity();  // target 2's far choice too; its near one is fine
  auto tour = planClusteredVisitOrder(p);
  ASSERT_TRUE(tour.ok()) << tour.error();
  EXPECT_EQ(tour->skipped, (std::vector<size_t>{1, 3}));  // 3 has no choices at all
  EXPECT_EQ(tour->order, (std::vector<size_t>{0, 2}));
  EXPECT_EQ(tour->choice, (std::vector<size_t>{0, 3}));
  EXPECT_NEAR(tour->cost, 3.0, 1e-12);

  VisitOrderConfig zero;
  zero.time_limit_ms = 0.0;
  auto greedy = planClusteredVisitOrder(p, zero);
  ASSERT_TRUE(greedy.ok());
  EXPECT_FALSE(greedy->converged);
  EXPECT_EQ(greedy->improvements, 0);

  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<std::vector<Eigen::Vector2d>> many(150);
  for (auto& t : many) {
    for (int c = 0; c < 4; ++c) t.emplace_back(u(rng), u(rng));
  }
  VisitOrderConfig tight;
  tight.time_limit_ms = 1.0;
  auto anytime = planClusteredVisitOrder(clusteredEuclidean(many, {0.5, 0.5}), tight);
  ASSERT_TRUE(anytime.ok());
  EXPECT_TRUE(isPermutationOf(anytime->order, 150));
  EXPECT_LE(anytime->cost, anytime->nearest_neighbour_cost);
  EXPECT_FALSE(anytime->converged);
}

TEST(ClusteredVisitOrder, MalformedInputIsAnError) {
  ClusteredVisitProblem p;
  p.first_node = {0, 2, 3};
  p.from_start = {1.0, 2.0, 3.0};
  p.between = Eigen::MatrixXd::Zero(3, 3);
  EXPECT_TRUE(planClusteredVisitOrder(p).ok());
  p.first_node = {0, 2, 1};
  EXPECT_FALSE(planClusteredVisitOrder(p).ok());
  p.first_node = {1, 2, 3};
  EXPECT_FALSE(planClusteredVisitOrder(p).ok());
  p.first_node = {0, 2, 3};
  p.between = Eigen::MatrixXd::Zero(2, 2);
  EXPECT_FALSE(planClusteredVisitOrder(p).ok());
  p.between = Eigen::MatrixXd::Zero(3, 3);
  p.to_end = {1.0};
  EXPECT_FALSE(planClusteredVisitOrder(p).ok());
  EXPECT_TRUE(planClusteredVisitOrder(ClusteredVisitProblem{}).ok());
}

TEST(VisitOrder, OrderNames) {
  EXPECT_EQ(*visitOrderFromString("paper"), VisitOrderKind::kPaper);
  EXPECT_EQ(*visitOrderFromString("shortest"), VisitOrderKind::kShortest);
  EXPECT_FALSE(visitOrderFromString("fastest").ok());
  EXPECT_STREQ(toString(VisitOrderKind::kShortest), "shortest");
}

}  // namespace
}  // namespace leaf_probe
