#include "leaf_probe/planning/prmce_planner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "leaf_probe/planning/motion_time.h"
#include "leaf_probe/planning/path_validator.h"
#include "planning_test_arm.h"

namespace leaf_probe {
namespace {

RoadmapBuildConfig plannerConfig() {
  RoadmapBuildConfig c;
  c.nodes = 300;
  c.neighbours = 10;
  c.seed = 3;
  c.threads = 2;
  testing_arm::testRanges(c.sample_lower_rad, c.sample_upper_rad);
  c.grid.min_m = {-1.6, -1.6, -0.6};
  c.grid.max_m = {1.6, 1.6, 1.6};
  c.grid.cell_size_m = 0.04;
  return c;
}

// A cluster of points filling a small box (a synthetic "plant").
std::vector<Eigen::Vector3d> blob(const Eigen::Vector3d& center, double half, std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> u(-half, half);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < n; ++i) pts.push_back(center + Eigen::Vector3d(u(rng), u(rng), u(rng)));
  return pts;
}

class PlannerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    arm_ = new testing_arm::TestArm();
    auto rm = buildRoadmap(*arm_, plannerConfig());
    ASSERT_TRUE(rm.ok()) << rm.error();
    roadmap_ = new Roadmap(std::move(rm).value());
  }
  static void TearDownTestSuite() {
    delete roadmap_;
    delete arm_;
  }
  /// Four blobs of 300 points, each 0.15 m above the probe box at a random roadmap node (inside the grid's z range).
  static std::vector<Eigen::Vector3d> blobsAboveTheProbe(std::mt19937& rng,
                                                         std::uniform_int_distribution<size_t>& node) {
    std::vector<Eigen::Vector3d> obstacles;
    for (int b = 0; b < 4; ++b) {
      std::vector<Obb> boxes;
      arm_->boxesInBase(roadmap_->nodes[node(rng)], boxes);
      for (const auto& p : blob(boxes.back().center + Eigen::Vector3d(0, 0, 0.15), 0.08, rng, 300)) {
        if (p.z() > -0.6 && p.z() < 1.6) obstacles.push_back(p);
      }
    }
    return obstacles;
  }
  static testing_arm::TestArm* arm_;
  static Roadmap* roadmap_;
};
testing_arm::TestArm* PlannerTest::arm_ = nullptr;
Roadmap* PlannerTest::roadmap_ = nullptr;

TEST_F(PlannerTest, RandomScenesGiveValidatedPathsOnly) {
  std::mt19937 rng(17);
  PathValidator validator(*arm_);
  size_t successes = 0, roadmap_paths = 0, queries = 0;
  for (int scene = 0; scene < 6; ++scene) {
    PrmcePlanner planner(*arm_, *roadmap_);
    std::vector<Eigen::Vector3d> obstacles;
    // Obstacles where the arm goes: near the probe of random roadmap nodes.
    std::uniform_int_distribution<size_t> any(0, roadmap_->nodes.size() - 1);
    for (int b = 0; b < 5; ++b) {
      std::vector<Obb> boxes;
      arm_->boxesInBase(roadmap_->nodes[any(rng)], boxes);
      const GridGeometry g(roadmap_->config.grid);
      uint32_t cell;
      for (const Eigen::Vector3d& p : blob(boxes.back().center + Eigen::Vector3d(0.0, 0.0, 0.15), 0.08, rng, 400)) {
        if (g.cellOf(p.x(), p.y(), p.z(), cell)) obstacles.push_back(p);  // the planner only knows the grid
      }
    }
    EXPECT_EQ(planner.addObstaclePoints(obstacles).outside_grid, 0u);
    EXPECT_GT(planner.numBlockedEdges(), 0u);
    ObstaclePoints index(obstacles);
    std::uniform_int_distribution<size_t> node(0, roadmap_->nodes.size() - 1);
    for (int q = 0; q < 25; ++q) {
      const JointVector start = roadmap_->nodes[node(rng)], goal = roadmap_->nodes[node(rng)];
      const PlanResult r = planner.plan(start, goal);
      ++queries;
      if (!r.ok()) {
        EXPECT_TRUE(r.path.empty());
        EXPECT_FALSE(r.message.empty());
        continue;
      }
      ++successes;
      roadmap_paths += !r.direct;
      ASSERT_GE(r.path.size(), 2u);
      EXPECT_EQ(r.path.front(), start);
      EXPECT_EQ(r.path.back(), goal);
      EXPECT_GE(r.total_ms, r.connect_ms);
      const ValidationReport v = validator.validate(r.path, index);
      ASSERT_TRUE(v.ok()) << "scene " << scene << " query " << q << ": " << v.obstacle_collisions
                          << " colliding samples, " << v.self_collisions << " self-colliding";
      EXPECT_LE(v.max_step_m, 0.005);
    }
  }
  std::cout << successes << "/" << queries << " queries succeeded, " << roadmap_paths << " via the roadmap\n";
  EXPECT_GT(successes, queries / 4);
  EXPECT_GT(roadmap_paths, 0u);
}

double pathLength(const ArmModel& arm, const std::vector<JointVector>& path) {
  double length = 0.0;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    length += referenceDistance(arm.referencePoints(path[i]), arm.referencePoints(path[i + 1]));
  }
  return length;
}

// No waypoint of `path` is joined by a free straight segment to a waypoint two or more further on.
void expectNoFreeShortcutLeft(const PrmcePlanner& planner, const std::vector<JointVector>& path, int query) {
  std::vector<Obb> scratch;
  for (size_t i = 0; i + 2 < path.size(); ++i) {
    for (size_t k = i + 2; k < path.size(); ++k) {
      EXPECT_NE(planner.checker().checkEdge(path[i], path[k], planner.occupancy(), scratch),
                EdgeChecker::Verdict::kFree)
          << "query " << query << ": waypoints " << i << " and " << k << " of " << path.size();
    }
  }
}

TEST_F(PlannerTest, PaperSmoothingOnlyRemovesWaypointsAndCornerCuttingOnlyShortens) {
  PlannerOnlineConfig paper;
  paper.corner_cutting_passes = 0;
  paper.farthest_shortcut = false;
  PlannerOnlineConfig cutting;
  cutting.farthest_shortcut = false;
  PrmcePlanner plain(*arm_, *roadmap_, paper), cut(*arm_, *roadmap_, cutting);
  std::mt19937 rng(31);
  std::uniform_int_distribution<size_t> node(0, roadmap_->nodes.size() - 1);
  const std::vector<Eigen::Vector3d> obstacles = blobsAboveTheProbe(rng, node);
  plain.addObstaclePoints(obstacles);
  cut.addObstaclePoints(obstacles);
  PathValidator validator(*arm_);
  const ObstaclePoints index(obstacles);
  int compared = 0;
  for (int q = 0; q < 60; ++q) {
    const JointVector a = roadmap_->nodes[node(rng)], b = roadmap_->nodes[node(rng)];
    const PlanResult rp = plain.plan(a, b), rc = cut.plan(a, b);
    ASSERT_EQ(rp.ok(), rc.ok());
    if (!rp.ok() || rp.direct) continue;
    EXPECT_LE(rp.path.size(), rp.roadmap_waypoints);  // the paper's rule only deletes waypoints
    EXPECT_LE(pathLength(*arm_, rc.path), pathLength(*arm_, rp.path) + 1e-9);
    EXPECT_TRUE(validator.validate(rc.path, index).ok());
    ++compared;
  }
  EXPECT_GT(compared, 3);
}

TEST_F(PlannerTest, FarthestShortcutLeavesNoFreeShortcutAndOnlyRemovesStops) {
  PlannerOnlineConfig off;
  off.farthest_shortcut = false;
  PlannerOnlineConfig on;  // after the paper's rule, so that its path is the other one's with waypoints removed
  on.paper_shortcut_rule = true;
  PrmcePlanner without(*arm_, *roadmap_, off), with(*arm_, *roadmap_, on);
  std::mt19937 rng(43);
  std::uniform_int_distribution<size_t> node(0, roadmap_->nodes.size() - 1);
  const std::vector<Eigen::Vector3d> obstacles = blobsAboveTheProbe(rng, node);
  without.addObstaclePoints(obstacles);
  with.addObstaclePoints(obstacles);
  PathValidator validator(*arm_);
  const ObstaclePoints index(obstacles);
  const MotionLimits limits;
  int compared = 0, fewer = 0;
  for (int q = 0; q < 60; ++q) {
    const JointVector a = roadmap_->nodes[node(rng)], b = roadmap_->nodes[node(rng)];
    const PlanResult r0 = without.plan(a, b), r1 = with.plan(a, b);
    ASSERT_EQ(r0.ok(), r1.ok());
    if (!r1.ok() || r1.direct) continue;
    ++compared;
    // The same path with waypoints removed: never more stops, never longer, never slower.
    EXPECT_LE(r1.path.size(), r0.path.size());
    fewer += r1.path.size() < r0.path.size();
    EXPECT_LE(pathLength(*arm_, r1.path), pathLength(*arm_, r0.path) + 1e-9);
    EXPECT_LE(pathTime(r1.path, limits), pathTime(r0.path, limits) + 1e-9);
    EXPECT_TRUE(validator.validate(r1.path, index).ok());
    expectNoFreeShortcutLeft(with, r1.path, q);
  }
  EXPECT_GT(compared, 3);
  EXPECT_GT(fewer, 0);  // the pass does remove stops the paper's rule and corner cutting leave
}

TEST_F(PlannerTest, FarthestShortcutInsteadOfThePaperRuleChecksLessAndLeavesNoFreeShortcut) {
  PlannerOnlineConfig paper_rule;
  paper_rule.paper_shortcut_rule = true;
  PrmcePlanner both(*arm_, *roadmap_, paper_rule), farthest(*arm_, *roadmap_);
  const PlannerOnlineConfig defaults;
  ASSERT_FALSE(defaults.paper_shortcut_rule);
  std::mt19937 rng(47);
  std::uniform_int_distribution<size_t> node(0, roadmap_->nodes.size() - 1);
  const std::vector<Eigen::Vector3d> obstacles = blobsAboveTheProbe(rng, node);
  both.addObstaclePoints(obstacles);
  farthest.addObstaclePoints(obstacles);
  PathValidator validator(*arm_);
  const ObstaclePoints index(obstacles);
  int compared = 0;
  size_t checks_both = 0, checks_farthest = 0;
  for (int q = 0; q < 60; ++q) {
    const JointVector a = roadmap_->nodes[node(rng)], b = roadmap_->nodes[node(rng)];
    const PlanResult r0 = both.plan(a, b), r1 = farthest.plan(a, b);
    ASSERT_EQ(r0.status, r1.status) << "query " << q;  // smoothing never changes whether a path is found
    if (!r1.ok() || r1.direct) continue;
    ++compared;
    checks_both += r0.edge_checks + r0.cached_checks;
    checks_farthest += r1.edge_checks + r1.cached_checks;
    EXPECT_LE(r1.path.size(), r1.roadmap_waypoints + 2 * static_cast<size_t>(defaults.corner_cutting_passes));
    EXPECT_TRUE(validator.validate(r1.path, index).ok()) << "query " << q;
    expectNoFreeShortcutLeft(farthest, r1.path, q);
  }
  EXPECT_GT(compared, 3);
  EXPECT_LT(checks_farthest, checks_both);  // the point of skipping the paper's rule
}

TEST_F(PlannerTest, BadInputGetsAClearReason) {
  PrmcePlanner planner(*arm_, *roadmap_);
  const JointVector ok = roadmap_->nodes[0];
  JointVector nan = ok;
  nan[3] = std::numeric_limits<double>::quiet_NaN();
  PlanResult r = planner.plan(nan, ok);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("finite"), std::string::npos);
  JointVector far = ok;
  far[0] = 20.0;
  r = planner.plan(ok, far);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("limits"), std::string::npos);
  JointVector down;
  down << 0, -1.57, 3.0, -1.57, 0, 0;  // forearm through the floor / pillar
  ASSERT_TRUE(arm_->inSelfCollision(down));
  EXPECT_EQ(planner.plan(down, ok).status, PlanStatus::kStartInCollision);
  EXPECT_EQ(planner.plan(ok, down).status, PlanStatus::kGoalInCollision);
  // Goal inside an obstacle cloud.
  std::vector<Obb> boxes;
  arm_->boxesInBase(ok, boxes);
  planner.addObstaclePoints(std::vector<Eigen::Vector3d>{boxes.back().center});
  r = planner.plan(roadmap_->nodes[1], ok);
  EXPECT_EQ(r.status, PlanStatus::kGoalInCollision);
  EXPECT_NE(r.message.find("occupied"), std::string::npos);
  EXPECT_TRUE(r.path.empty());
}

TEST_F(PlannerTest, BlockedDirectPathIsAvoidedAndClearingRestoresIt) {
  PrmcePlanner planner(*arm_, *roadmap_);
  std::mt19937 rng(5);
  std::uniform_int_distribution<size_t> node(0, roadmap_->nodes.size() - 1);
  PathValidator validator(*arm_);
  int avoided = 0;
  for (int trial = 0; trial < 40 && avoided < 3; ++trial) {
    const JointVector start = roadmap_->nodes[node(rng)], goal = roadmap_->nodes[node(rng)];
    planner.clearOccupancy();
    PlanResult direct = planner.plan(start, goal);
    if (!direct.ok() || !direct.direct) continue;
    // Put an obstacle on the flange's path halfway along the direct motion.
    const JointVector mid = 0.5 * (start + goal);
    std::vector<Obb> boxes;
    arm_->boxesInBase(mid, boxes);
    const auto pts = blob(boxes.back().center, 0.03, rng, 50);
    ASSERT_EQ(planner.addObstaclePoints(pts).outside_grid, 0u);
    const PlanResult detour = planner.plan(start, goal);
    if (!detour.ok()) continue;  // start or goal may now touch the obstacle's cells
    EXPECT_FALSE(detour.direct);
    EXPECT_TRUE(validator.validate(detour.path, ObstaclePoints(pts)).ok());
    ++avoided;
    planner.clearOccupancy();
    EXPECT_EQ(planner.numBlockedEdges(), 0u);
    EXPECT_TRUE(planner.plan(start, goal).direct);
  }
  EXPECT_GE(avoided, 1);
}

TEST_F(PlannerTest, AnEndCutOffFromItsNearestNodesIsConnectedFartherOut) {
  // An arm just retreated from a leaf can have every edge to its nearest roadmap nodes blocked and a free one a
  // little farther out: such an end gets more nodes before it is given up. With 2 neighbours and no retreat
  // waypoints, a plan that succeeds (not directly) from a start whose 2 nearest nodes are both cut off proves it.
  PlannerOnlineConfig config;
  config.connect_neighbours = 2;
  config.escape_lifts_m.clear();
  std::mt19937 rng(23);
  std::uniform_int_distribution<size_t> node(0, roadmap_->nodes.size() - 1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  PathValidator validator(*arm_);
  int cut_off = 0, rescued = 0;
  for (int scene = 0; scene < 8; ++scene) {
    PrmcePlanner planner(*arm_, *roadmap_, config);
    const std::vector<Eigen::Vector3d> obstacles = blobsAboveTheProbe(rng, node);
    planner.addObstaclePoints(obstacles);
    const ObstaclePoints index(obstacles);
    std::vector<Obb> scratch;
    for (int q = 0; q < 40; ++q) {
      // A start between two roadmap nodes (a roadmap node would be its own nearest node).
      const JointVector start = roadmap_->nodes[node(rng)] + 0.3 * unit(rng) * JointVector::Ones();
      const JointVector goal = roadmap_->nodes[node(rng)];
      if (!arm_->limits().contains(start) || !validator.validate({start, start}, index).ok()) continue;
      std::vector<std::pair<double, size_t>> by_distance;
      for (size_t n = 0; n < roadmap_->nodes.size(); ++n)
        by_distance.push_back({(roadmap_->nodes[n] - start).squaredNorm(), n});
      std::partial_sort(by_distance.begin(), by_distance.begin() + 2, by_distance.end());
      // Blocked even with boxes grown for a fine step (so blocked for the planner's refined check too).
      constexpr double kFineGuardM = 0.0005;
      bool both_cut = true;
      for (int k = 0; k < 2; ++k) {
        both_cut &= planner.checker().checkEdge(start, roadmap_->nodes[by_distance[k].second], planner.occupancy(),
                                                scratch, kFineGuardM) != EdgeChecker::Verdict::kFree;
      }
      if (!both_cut) continue;
      ++cut_off;
      const PlanResult r = planner.plan(start, goal);
      if (!r.ok() || r.direct) continue;
      ++rescued;
      EXPECT_TRUE(validator.validate(r.path, index).ok());
      EXPECT_EQ(r.retreat_waypoints, 0u) << "retreat waypoints are off in this test";
    }
  }
  std::printf("%d starts cut off from their 2 nearest nodes, %d of them planned through farther ones\n", cut_off,
              rescued);
  EXPECT_GT(rescued, 0);
}

TEST_F(PlannerTest, ClearingCellsUnblocksOnlyWhatNoOtherCellBlocks) {
  PrmcePlanner planner(*arm_, *roadmap_);
  const uint32_t n = GridGeometry(roadmap_->config.grid).numCells();
  std::vector<uint32_t> a, b;
  for (uint32_t c = 0; c < n; c += 53) (c % 2 ? a : b).push_back(c);
  planner.addOccupiedCells(a);
  const size_t blocked_a = planner.numBlockedEdges();
  planner.addOccupiedCells(b);
  const size_t blocked_ab = planner.numBlockedEdges();
  EXPECT_GE(blocked_ab, blocked_a);
  planner.clearCells(b);
  EXPECT_EQ(planner.numBlockedEdges(), blocked_a);
  planner.clearCells(a);
  EXPECT_EQ(planner.numBlockedEdges(), 0u);
  for (size_t e = 0; e < roadmap_->edges.size(); ++e) ASSERT_FALSE(planner.edgeBlocked(e));
}

TEST_F(PlannerTest, FullyBlockedWorkspaceReportsNoConnection) {
  PrmcePlanner planner(*arm_, *roadmap_);
  // A wall of points in front of the robot cuts most of the roadmap.
  std::vector<Eigen::Vector3d> wall;
  for (double y = -1.6; y < 1.6; y += 0.02)
    for (double z = -0.6; z < 1.6; z += 0.02) wall.emplace_back(-0.7, y, z);
  planner.addObstaclePoints(wall);
  std::mt19937 rng(9);
  std::uniform_int_distribution<size_t> node(0, roadmap_->nodes.size() - 1);
  ObstaclePoints index(wall);
  PathValidator validator(*arm_);
  int failures = 0;
  for (int i = 0; i < 30; ++i) {
    const PlanResult r = planner.plan(roadmap_->nodes[node(rng)], roadmap_->nodes[node(rng)]);
    if (r.ok()) {
      EXPECT_TRUE(validator.validate(r.path, index).ok());
    } else {
      ++failures;
      EXPECT_TRUE(r.path.empty());
    }
  }
  EXPECT_GT(failures, 0);
}

// Start/goal roadmap nodes whose direct path is free on an empty grid.
std::pair<JointVector, JointVector> directPair(PrmcePlanner& planner, const Roadmap& roadmap, std::mt19937& rng) {
  std::uniform_int_distribution<size_t> node(0, roadmap.nodes.size() - 1);
  for (;;) {
    const JointVector start = roadmap.nodes[node(rng)], goal = roadmap.nodes[node(rng)];
    if (start != goal && planner.plan(start, goal).direct) return {start, goal};
  }
}

TEST_F(PlannerTest, CachedFreeSegmentIsCheckedAgainOnlyWhenItsCellsBecomeOccupied) {
  PrmcePlanner planner(*arm_, *roadmap_);
  std::mt19937 rng(8);
  PathValidator validator(*arm_);
  const GridGeometry g(roadmap_->config.grid);
  int tested = 0;
  for (int trial = 0; trial < 30 && tested < 3; ++trial) {
    planner.clearOccupancy();
    const auto [start, goal] = directPair(planner, *roadmap_, rng);
    // The direct verdict is cached: asked again, nothing is checked.
    PlanResult again = planner.plan(start, goal);
    ASSERT_TRUE(again.direct);
    EXPECT_EQ(again.edge_checks, 0u);
    EXPECT_EQ(again.cached_checks, 1u);
    // A point in a cell outside the segment's region keeps the verdict.
    std::vector<CellRange> region;
    std::vector<Obb> scratch;
    planner.checker().regionOfEdge(start, goal, scratch, region, g);
    std::vector<Eigen::Vector3d> far;
    for (uint32_t c = 0; c < g.numCells() && far.empty(); c += 101) {
      const Eigen::Vector3i idx(
          static_cast<int>(c % static_cast<uint32_t>(g.dims().x())),
          static_cast<int>(c / static_cast<uint32_t>(g.dims().x()) % static_cast<uint32_t>(g.dims().y())),
          static_cast<int>(c / static_cast<uint32_t>(g.dims().x() * g.dims().y())));
      bool in = false;
      for (const CellRange& r : region) {
        in = in || ((idx.array() >= Eigen::Array3i(r.lo[0], r.lo[1], r.lo[2])).all() &&
                    (idx.array() <= Eigen::Array3i(r.hi[0], r.hi[1], r.hi[2])).all());
      }
      if (!in) far.push_back(g.origin() + (idx.cast<double>().array() + 0.5).matrix() * g.cellSize());
    }
    if (far.empty()) continue;
    ASSERT_EQ(planner.addObstaclePoints(far).newly_occupied, 1u);
    again = planner.plan(start, goal);
    ASSERT_TRUE(again.direct);
    EXPECT_EQ(again.cached_checks, 1u);
    EXPECT_EQ(again.edge_checks, 0u);
    // An obstacle on the flange's path halfway along the motion: the cached free verdict must go (a stale one
    // would return the direct path through the obstacle).
    std::vector<Obb> boxes;
    arm_->boxesInBase(0.5 * (start + goal), boxes);
    const auto pts = blob(boxes.back().center, 0.03, rng, 50);
    ASSERT_GT(planner.addObstaclePoints(pts).newly_occupied, 0u);
    // On a short motion the blob can reach the arm at an end: then there is no motion to re-check.
    if (!planner.checker().configFree(start, planner.occupancy(), scratch) ||
        !planner.checker().configFree(goal, planner.occupancy(), scratch)) {
      continue;
    }
    const PlanResult detour = planner.plan(start, goal);
    EXPECT_FALSE(detour.direct);
    EXPECT_GE(detour.edge_checks, 1u) << toString(detour.status) << ": " << detour.message;
    if (detour.ok()) {
      EXPECT_TRUE(validator.validate(detour.path, ObstaclePoints(pts)).ok());
    }
    ++tested;
  }
  EXPECT_GE(tested, 2);
}

TEST_F(PlannerTest, CachedOccupiedSegmentIsCheckedAgainWhenItsCellsAreCleared) {
  PrmcePlanner planner(*arm_, *roadmap_);
  std::mt19937 rng(12);
  const GridGeometry g(roadmap_->config.grid);
  int tested = 0;
  for (int trial = 0; trial < 30 && tested < 3; ++trial) {
    planner.clearOccupancy();
    const auto [start, goal] = directPair(planner, *roadmap_, rng);
    std::vector<Obb> boxes;
    arm_->boxesInBase(0.5 * (start + goal), boxes);
    std::vector<uint32_t> cells;
    for (const Eigen::Vector3d& p : blob(boxes.back().center, 0.03, rng, 50)) {
      uint32_t c;
      if (g.cellOf(p.x(), p.y(), p.z(), c)) cells.push_back(c);
    }
    ASSERT_GT(planner.addOccupiedCells(cells), 0u);
    if (planner.plan(start, goal).direct) continue;  // not expected: the obstacle sits on the flange's path
    EXPECT_FALSE(planner.plan(start, goal).direct);  // the occupied verdict, from the cache or not
    // Freed cells (not clearOccupancy): the occupied verdict must go, and the direct path come back.
    planner.clearCells(cells);
    const PlanResult r = planner.plan(start, goal);
    EXPECT_TRUE(r.direct);
    EXPECT_GE(r.edge_checks, 1u);
    ++tested;
  }
  EXPECT_GE(tested, 2);
}

TEST_F(PlannerTest, SegmentCacheGivesTheUncachedDirectVerdictsUnderChangingOccupancy) {
  // Two planners, with and without the cache, see the same occupancy updates (points added, cells cleared, the
  // whole grid cleared and refilled, as the job does) and the same moves (a move's goal is the next one's start,
  // so connections are asked for again). The direct-path verdict is the first check of every query and the
  // cache must give it exactly as a fresh check would; every cached planner's path is valid for the points the
  // grid holds at that moment.
  PlannerOnlineConfig off;
  off.segment_cache_entries = 0;
  PrmcePlanner cached(*arm_, *roadmap_), fresh(*arm_, *roadmap_, off);
  std::mt19937 rng(21);
  std::uniform_int_distribution<size_t> node(0, roadmap_->nodes.size() - 1);
  const GridGeometry g(roadmap_->config.grid);
  PathValidator validator(*arm_);
  std::vector<Eigen::Vector3d> points;  // what the grid holds
  size_t queries = 0, from_cache = 0, direct = 0, roadmap_paths = 0;
  JointVector at = roadmap_->nodes[node(rng)];
  for (int step = 0; step < 40; ++step) {
    const int op = step % 4;
    if (op == 0 || op == 1) {  // a blob near where the arm goes
      std::vector<Obb> boxes;
      arm_->boxesInBase(roadmap_->nodes[node(rng)], boxes);
      std::vector<Eigen::Vector3d> pts;
      for (const Eigen::Vector3d& p : blob(boxes.back().center + Eigen::Vector3d(0, 0, 0.1), 0.06, rng, 200)) {
        uint32_t c;
        if (g.cellOf(p.x(), p.y(), p.z(), c)) pts.push_back(p);
      }
      cached.addObstaclePoints(pts);
      fresh.addObstaclePoints(pts);
      points.insert(points.end(), pts.begin(), pts.end());
    } else if (op == 2 && !points.empty()) {  // free the cells of a random half of the points
      std::vector<uint32_t> cells;
      std::vector<Eigen::Vector3d> kept;
      std::vector<char> freed(g.numCells(), 0);
      for (const Eigen::Vector3d& p : points) {
        uint32_t c = 0;
        ASSERT_TRUE(g.cellOf(p.x(), p.y(), p.z(), c));
        if (!freed[c] && rng() % 2) {
          freed[c] = 1;
          cells.push_back(c);
        }
      }
      for (const Eigen::Vector3d& p : points) {
        uint32_t c = 0;
        g.cellOf(p.x(), p.y(), p.z(), c);
        if (!freed[c]) kept.push_back(p);
      }
      cached.clearCells(cells);
      fresh.clearCells(cells);
      points = kept;
    } else {  // clear everything and refill with what was there
      cached.clearOccupancy();
      fresh.clearOccupancy();
      cached.addObstaclePoints(points);
      fresh.addObstaclePoints(points);
    }
    const ObstaclePoints index(points);
    for (int q = 0; q < 8; ++q) {
      const JointVector goal = roadmap_->nodes[node(rng)];
      const PlanResult a = cached.plan(at, goal), b = fresh.plan(at, goal);
      ++queries;
      from_cache += a.cached_checks;
      EXPECT_EQ(a.direct, b.direct) << "step " << step << " query " << q;
      if (a.status == PlanStatus::kStartInCollision || a.status == PlanStatus::kGoalInCollision ||
          a.status == PlanStatus::kInvalidInput) {
        EXPECT_EQ(a.status, b.status);
      }
      if (a.ok()) {
        direct += a.direct;
        roadmap_paths += !a.direct;
        EXPECT_TRUE(validator.validate(a.path, index).ok()) << "step " << step << " query " << q;
        at = goal;
      }
    }
  }
  EXPECT_GT(from_cache, 20u);  // the cache was used
  EXPECT_GT(direct, 10u);
  EXPECT_GT(roadmap_paths, 10u);
}

TEST_F(PlannerTest, IncrementalOccupancyUpdatesGiveTheClearAndRefillVerdicts) {
  // The job's way of updating before: clear everything, then every point again; now setObstaclePoints, which
  // frees the cells no point falls in any more and marks the new ones. Three planners see the same point sets
  // (blobs added, cells freed, points replaced as the scan fusion does) and the same chained moves: `refill`
  // (segment cache, clear + refill), `incremental` (segment cache, setObstaclePoints) and `fresh` (no cache,
  // clear + refill). The grids and blocked edges must be identical, the direct verdict the same on every query,
  // and every incremental path valid for the points of that moment; the incremental planner keeps more cached
  // verdicts across the updates.
  PlannerOnlineConfig off;
  off.segment_cache_entries = 0;
  PrmcePlanner refill(*arm_, *roadmap_), incremental(*arm_, *roadmap_), fresh(*arm_, *roadmap_, off);
  std::mt19937 rng(33);
  std::uniform_int_distribution<size_t> node(0, roadmap_->nodes.size() - 1);
  const GridGeometry g(roadmap_->config.grid);
  PathValidator validator(*arm_);
  auto nearArm = [&] {
    std::vector<Obb> boxes;
    arm_->boxesInBase(roadmap_->nodes[node(rng)], boxes);
    std::vector<Eigen::Vector3d> pts;
    for (const Eigen::Vector3d& p : blob(boxes.back().center + Eigen::Vector3d(0, 0, 0.1), 0.06, rng, 200)) {
      uint32_t c;
      if (g.cellOf(p.x(), p.y(), p.z(), c)) pts.push_back(p);
    }
    return pts;
  };
  std::vector<Eigen::Vector3d> points;
  size_t queries = 0, direct = 0, kept_incremental = 0, kept_refill = 0, freed_updates = 0;
  JointVector at = roadmap_->nodes[node(rng)];
  for (int step = 0; step < 40; ++step) {
    const int op = step % 4;
    if (op == 0 || op == 1) {  // the occupancy only grows (a new view)
      const auto pts = nearArm();
      points.insert(points.end(), pts.begin(), pts.end());
    } else {  // some points go (explained by a scan), others come (op 2) or not (op 3)
      std::vector<char> dropped(g.numCells(), 0);
      for (const Eigen::Vector3d& p : points) {
        uint32_t c = 0;
        ASSERT_TRUE(g.cellOf(p.x(), p.y(), p.z(), c));
        if (rng() % 3 == 0) dropped[c] = 1;
      }
      std::vector<Eigen::Vector3d> kept;
      for (const Eigen::Vector3d& p : points) {
        uint32_t c = 0;
        g.cellOf(p.x(), p.y(), p.z(), c);
        if (!dropped[c]) kept.push_back(p);
      }
      if (op == 2) {
        const auto pts = nearArm();
        kept.insert(kept.end(), pts.begin(), pts.end());
      }
      freed_updates += kept.size() < points.size();
      points = kept;
    }
    const size_t before_incremental = incremental.numCachedSegments(), before_refill = refill.numCachedSegments();
    incremental.setObstaclePoints(points);
    for (PrmcePlanner* p : {&refill, &fresh}) {
      p->clearOccupancy();
      p->addObstaclePoints(points);
    }
    kept_incremental += std::min(before_incremental, incremental.numCachedSegments());
    kept_refill += std::min(before_refill, refill.numCachedSegments());
    ASSERT_EQ(incremental.occupancy().occupiedCells(), fresh.occupancy().occupiedCells()) << "step " << step;
    ASSERT_EQ(incremental.numBlockedEdges(), fresh.numBlockedEdges()) << "step " << step;
    for (size_t e = 0; e < roadmap_->edges.size(); ++e) {
      ASSERT_EQ(incremental.edgeBlocked(e), fresh.edgeBlocked(e)) << "step " << step << " edge " << e;
    }
    const ObstaclePoints index(points);
    for (int q = 0; q < 8; ++q) {
      const JointVector goal = roadmap_->nodes[node(rng)];
      const PlanResult a = incremental.plan(at, goal), b = refill.plan(at, goal), c = fresh.plan(at, goal);
      ++queries;
      EXPECT_EQ(a.direct, c.direct) << "step " << step << " query " << q;
      EXPECT_EQ(b.direct, c.direct) << "step " << step << " query " << q;
      if (c.status == PlanStatus::kStartInCollision || c.status == PlanStatus::kGoalInCollision) {
        EXPECT_EQ(a.status, c.status);
      }
      if (a.ok()) {
        direct += a.direct;
        EXPECT_TRUE(validator.validate(a.path, index).ok()) << "step " << step << " query " << q;
        at = goal;
      }
    }
  }
  EXPECT_GT(freed_updates, 10u);
  EXPECT_GT(direct, 10u);
  EXPECT_GT(kept_incremental, kept_refill);  // what the incremental update is for
}

TEST_F(PlannerTest, CsrSearchAndEarlyExitGiveThePreviousPlannersPaths) {
  // The A* over CSR arrays (no per-run set-up) against boost::astar_search on the filtered graph, and the edge test
  // with the early exit against the previous order: the same verdicts and searches, so the same statuses and
  // paths on every query (among obstacles, so that many queries are roadmap queries with refused connections).
  PlannerOnlineConfig previous;
  previous.csr_search = false;
  previous.edge_test_early_exit = false;
  std::mt19937 rng(44);
  std::uniform_int_distribution<size_t> node(0, roadmap_->nodes.size() - 1);
  const GridGeometry g(roadmap_->config.grid);
  size_t roadmap_paths = 0, failures = 0;
  for (int scene = 0; scene < 4; ++scene) {
    PrmcePlanner now(*arm_, *roadmap_), before(*arm_, *roadmap_, previous);
    std::vector<Eigen::Vector3d> obstacles;
    for (int b = 0; b < 6; ++b) {
      std::vector<Obb> boxes;
      arm_->boxesInBase(roadmap_->nodes[node(rng)], boxes);
      for (const Eigen::Vector3d& p : blob(boxes.back().center + Eigen::Vector3d(0.0, 0.0, 0.12), 0.08, rng, 300)) {
        uint32_t c;
        if (g.cellOf(p.x(), p.y(), p.z(), c)) obstacles.push_back(p);
      }
    }
    now.setObstaclePoints(obstacles);
    before.addObstaclePoints(obstacles);
    JointVector at = roadmap_->nodes[node(rng)];
    for (int q = 0; q < 30; ++q) {
      const JointVector goal = roadmap_->nodes[node(rng)];
      const PlanResult a = now.plan(at, goal), b = before.plan(at, goal);
      ASSERT_EQ(a.status, b.status) << "scene " << scene << " query " << q;
      ASSERT_EQ(a.path, b.path) << "scene " << scene << " query " << q;
      EXPECT_EQ(a.edge_checks, b.edge_checks);
      roadmap_paths += a.ok() && !a.direct;
      failures += !a.ok();
      if (a.ok()) at = goal;
    }
  }
  EXPECT_GT(roadmap_paths, 20u);
}

}  // namespace
}  // namespace leaf_probe
