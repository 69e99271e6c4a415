#include "leaf_probe/planning/swept_volume.h"

#include <gtest/gtest.h>

#include <random>
#include <set>

#include "planning_test_arm.h"

namespace leaf_probe {
namespace {

GridConfig workspaceGrid() {
  GridConfig c;
  c.min_m = {-1.6, -1.6, -0.8};
  c.max_m = {1.6, 1.6, 1.6};
  c.cell_size_m = 0.04;
  return c;
}

JointVector randomConfig(std::mt19937& rng) {
  JointVector lo, hi;
  testing_arm::testRanges(lo, hi);
  JointVector q;
  for (int j = 0; j < kNumJoints; ++j) q[j] = std::uniform_real_distribution<double>(lo[j], hi[j])(rng);
  return q;
}

// Cells hit by points densely sampled on and inside every box along a densely interpolated edge.
std::set<uint32_t> denseCells(const ArmModel& arm, const GridGeometry& g, const JointVector& a, const JointVector& b,
                              std::mt19937& rng, int configs, int points_per_box) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::set<uint32_t> cells;
  std::vector<Obb> boxes;
  for (int s = 0; s <= configs; ++s) {
    arm.boxesInBase(a + (b - a) * (static_cast<double>(s) / configs), boxes);
    for (const Obb& box : boxes) {
      for (int i = 0; i < points_per_box; ++i) {
        Eigen::Vector3d p(u(rng), u(rng), u(rng));
        if (i < 8)
          p = Eigen::Vector3d((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1);
        else if (i % 2 == 0)
          p[i % 3] = (i % 4 == 0) ? 1.0 : -1.0;  // surface points
        const Eigen::Vector3d w = box.center + box.axes * p.cwiseProduct(box.half_extents_m);
        uint32_t c;
        if (g.cellOf(w.x(), w.y(), w.z(), c)) cells.insert(c);
      }
    }
  }
  return cells;
}

TEST(SweptVolume, CoarseToFineOrderVisitsEverySampleOnce) {
  for (int m : {1, 2, 3, 7, 8, 33}) {
    std::vector<int> order = coarseToFineOrder(m);
    ASSERT_EQ(order.size(), static_cast<size_t>(m + 1));
    std::sort(order.begin(), order.end());
    for (int i = 0; i <= m; ++i) EXPECT_EQ(order[static_cast<size_t>(i)], i);
  }
}

TEST(SweptVolume, MotionBoundIsNeverExceededByBoxCorners) {
  testing_arm::TestArm arm;
  MotionBound bound(arm);
  std::mt19937 rng(21);
  std::vector<Obb> ba, bb;
  for (int trial = 0; trial < 500; ++trial) {
    const JointVector a = randomConfig(rng), b = randomConfig(rng);
    arm.boxesInBase(a, ba);
    arm.boxesInBase(b, bb);
    for (size_t i = 0; i < ba.size(); ++i) {
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d s((c & 1) ? 1 : -1, (c & 2) ? 1 : -1, (c & 4) ? 1 : -1);
        const double moved = ((ba[i].center + ba[i].axes * s.cwiseProduct(ba[i].half_extents_m)) -
                              (bb[i].center + bb[i].axes * s.cwiseProduct(bb[i].half_extents_m)))
                                 .norm();
        ASSERT_LE(moved, bound.boxMotion(i, b - a) + 1e-12);  // chord <= arc <= bound
      }
    }
  }
}

TEST(SweptVolume, MotionBoundCoversThePathOfEveryBoxPointAndIsTighterThanTheChainBound) {
  // The arc length (summed over fine steps) of box corners and interior points along straight joint-space segments,
  // whole and relative to an intermediate frame, never exceeds the bound.
  testing_arm::TestArm arm;
  MotionBound bound(arm);
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  constexpr int kSteps = 400;
  for (int trial = 0; trial < 60; ++trial) {
    const JointVector a = randomConfig(rng), b = randomConfig(rng);
    const int first = 1 + trial % 3;  // motion relative to frame first - 1
    for (size_t i = 0; i < arm.boxes().size(); ++i) {
      const ArmBox& box = arm.boxes()[i];
      std::vector<Eigen::Vector3d> local;
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d s((c & 1) ? 1 : -1, (c & 2) ? 1 : -1, (c & 4) ? 1 : -1);
        local.push_back(box.box_in_frame.center +
                        box.box_in_frame.axes * s.cwiseProduct(box.box_in_frame.half_extents_m));
      }
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector3d s(unit(rng), unit(rng), unit(rng));
        local.push_back(box.box_in_frame.center +
                        box.box_in_frame.axes * s.cwiseProduct(box.box_in_frame.half_extents_m));
      }
      auto pointAt = [&](const JointVector& q, const Eigen::Vector3d& p, bool relative) {
        const auto T = arm.framesInBase(q);
        const Eigen::Vector3d world = T[static_cast<size_t>(box.frame - 1)] * p;
        if (!relative || first == 1) return world;
        return Eigen::Vector3d(T[static_cast<size_t>(first - 2)].inverse() * world);
      };
      for (bool relative : {false, true}) {
        for (const Eigen::Vector3d& p : local) {
          double arc = 0.0;
          Eigen::Vector3d prev = pointAt(a, p, relative);
          for (int step = 1; step <= kSteps; ++step) {
            const Eigen::Vector3d cur = pointAt(a + (b - a) * (static_cast<double>(step) / kSteps), p, relative);
            arc += (cur - prev).norm();
            prev = cur;
          }
          const double limit = relative ? bound.boxMotion(i, b - a, first, box.frame) : bound.boxMotion(i, b - a);
          ASSERT_LE(arc, limit + 1e-9) << "box " << i << " trial " << trial << (relative ? " relative" : "");
        }
      }
    }
  }
  // The upper arm (frame 2, 0.72 m long) turning about joint 1: its points are at most about 0.72 m from that axis
  // (the bound through the chain of links counts the shoulder height and the box's reach from the elbow on top).
  JointVector dq = JointVector::Zero();
  dq[0] = 1.0;
  EXPECT_LT(bound.boxMotion(0, dq), 0.80);
}

TEST(SweptVolume, ContainsEveryCellOfADenseSampling) {
  testing_arm::TestArm arm;
  GridGeometry g(workspaceGrid());
  SweptVolume swept(arm, g, SweptVolumeConfig{});
  SweptScratch scratch;
  std::mt19937 rng(22);
  size_t total_swept = 0, total_dense = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const JointVector a = randomConfig(rng);
    JointVector dq;
    for (int j = 0; j < kNumJoints; ++j) dq[j] = std::uniform_real_distribution<double>(-0.4, 0.4)(rng);
    const JointVector b = a + dq;
    std::vector<uint32_t> cells;
    ASSERT_TRUE(swept.edgeCells(a, b, false, scratch, cells));
    ASSERT_TRUE(std::is_sorted(cells.begin(), cells.end()));
    const std::set<uint32_t> dense = denseCells(arm, g, a, b, rng, 1500, 300);
    for (uint32_t c : dense) {
      ASSERT_TRUE(std::binary_search(cells.begin(), cells.end(), c)) << "trial " << trial << " missed cell " << c;
    }
    total_swept += cells.size();
    total_dense += dense.size();
  }
  const double extra = static_cast<double>(total_swept) / static_cast<double>(total_dense) - 1.0;
  std::cout << "swept volume extra cells vs dense sampling: " << extra * 100.0 << " %\n";
  EXPECT_LT(extra, 1.0);  // conservative, but not absurdly so
}

TEST(SweptVolume, SelfCollisionAlongTheEdgeIsReported) {
  testing_arm::TestArm arm(0.0);  // floor at the base: pointing the forearm down collides
  GridGeometry g(workspaceGrid());
  SweptVolume swept(arm, g, SweptVolumeConfig{});
  SweptScratch scratch;
  std::vector<uint32_t> cells;
  JointVector up, down;
  up << 0, -1.57, 0, -1.57, 0, 0;
  down << 0, -1.57, 3.0, -1.57, 0, 0;
  ASSERT_FALSE(arm.inSelfCollision(up));
  EXPECT_FALSE(swept.edgeCells(up, down, true, scratch, cells));
  EXPECT_TRUE(swept.edgeCells(up, down, false, scratch, cells));
}

// The online checker and the offline swept volume agree: an occupied cell blocks the edge exactly if the edge's
// swept volume contains it (both use the same guard samples and inflation; the paper's extra bisection samples
// only add cells, so they are switched off here).
TEST(EdgeChecker, AgreesWithSweptVolumeForSingleOccupiedCells) {
  testing_arm::TestArm arm;
  GridGeometry g(workspaceGrid());
  SweptVolumeConfig config;
  config.max_extra_bisections = 0;
  SweptVolume swept(arm, g, config);
  EdgeChecker checker(arm, config);
  SweptScratch scratch;
  std::vector<Obb> boxes;
  std::mt19937 rng(23);
  OccupancyGrid occ(g);
  for (int trial = 0; trial < 10; ++trial) {
    const JointVector a = randomConfig(rng);
    JointVector dq;
    for (int j = 0; j < kNumJoints; ++j) dq[j] = std::uniform_real_distribution<double>(-0.3, 0.3)(rng);
    const JointVector b = a + dq;
    std::vector<uint32_t> cells;
    swept.edgeCells(a, b, false, scratch, cells);
    ASSERT_FALSE(cells.empty());
    // A few cells inside the volume, a few just outside.
    for (int i = 0; i < 10; ++i) {
      const uint32_t inside = cells[std::uniform_int_distribution<size_t>(0, cells.size() - 1)(rng)];
      occ.clearAll();
      occ.setOccupied({inside});
      EXPECT_EQ(checker.checkEdge(a, b, occ, boxes), EdgeChecker::Verdict::kOccupied);
    }
    occ.clearAll();
    EXPECT_EQ(checker.checkEdge(a, b, occ, boxes), EdgeChecker::Verdict::kFree);
    std::vector<uint32_t> outside;
    for (uint32_t c = 0; c < g.numCells() && outside.size() < 2000; c += 97) {
      if (!std::binary_search(cells.begin(), cells.end(), c)) outside.push_back(c);
    }
    occ.setOccupied(outside);
    EXPECT_EQ(checker.checkEdge(a, b, occ, boxes), EdgeChecker::Verdict::kFree);
  }
}

TEST(EdgeChecker, HierarchicalTestGivesTheVerdictOfTestingEverySample) {
  // Clustered obstacles (a few blobs of cells) and long edges: spans far from the blobs are cleared at once, spans
  // near them are halved down to single samples; the verdict must equal the flat per-sample test, with the early
  // exit at span middles (default) and without it (the previous order).
  testing_arm::TestArm arm;
  GridGeometry g(workspaceGrid());
  SweptVolumeConfig config;
  EdgeChecker checker(arm, config), previous(arm, config);
  previous.setEarlyExit(false);
  std::vector<Obb> boxes;
  std::mt19937 rng(31);
  OccupancyGrid occ(g);
  int occupied = 0, free = 0;
  for (int scene = 0; scene < 6; ++scene) {
    occ.clearAll();
    std::vector<uint32_t> cells;
    for (int blob = 0; blob < 10; ++blob) {
      const Eigen::Vector3i c(std::uniform_int_distribution<int>(0, g.dims().x() - 1)(rng),
                              std::uniform_int_distribution<int>(0, g.dims().y() - 1)(rng),
                              std::uniform_int_distribution<int>(0, g.dims().z() - 1)(rng));
      for (int i = -3; i <= 3; ++i) {
        for (int j = -3; j <= 3; ++j) {
          for (int k = -2; k <= 2; ++k) {
            const Eigen::Vector3i p = c + Eigen::Vector3i(i, j, k);
            if ((p.array() >= 0).all() && (p.array() < g.dims().array()).all())
              cells.push_back(g.index(p.x(), p.y(), p.z()));
          }
        }
      }
    }
    occ.setOccupied(cells);
    for (int trial = 0; trial < 60; ++trial) {
      const JointVector a = randomConfig(rng);
      JointVector dq;
      for (int j = 0; j < kNumJoints; ++j) dq[j] = std::uniform_real_distribution<double>(-1.2, 1.2)(rng);
      const JointVector b = a + dq;
      for (double guard : {0.0, config.max_sample_motion_m / 4.0}) {
        const auto hierarchical = checker.checkEdge(a, b, occ, boxes, guard);
        const auto flat = checker.checkEdgeEverySample(a, b, occ, boxes, guard);
        EXPECT_EQ(hierarchical, flat) << "scene " << scene << " edge " << trial << " guard " << guard;
        EXPECT_EQ(previous.checkEdge(a, b, occ, boxes, guard), flat) << "scene " << scene << " edge " << trial;
        occupied += flat == EdgeChecker::Verdict::kOccupied;
        free += flat == EdgeChecker::Verdict::kFree;
      }
    }
  }
  EXPECT_GT(occupied, 50);
  EXPECT_GT(free, 50);
}

TEST(EdgeChecker, CellsOutsideTheEdgeRegionNeverChangeItsVerdict) {
  // regionOfEdge bounds every cell checkEdge can look at (either guard): occupying cells outside it leaves the
  // verdict as it was, whatever else is occupied; cells inside it do change verdicts (so the test is not
  // vacuous). The planner's segment cache relies on this to keep verdicts across occupancy updates.
  testing_arm::TestArm arm;
  GridGeometry g(workspaceGrid());
  SweptVolumeConfig config;
  EdgeChecker checker(arm, config);
  std::vector<Obb> boxes;
  std::vector<CellRange> region;
  std::mt19937 rng(41);
  std::uniform_int_distribution<uint32_t> any_cell(0, g.numCells() - 1);
  int changed_by_inside = 0, free_before = 0, outside_tested = 0;
  for (int trial = 0; trial < 120; ++trial) {
    const JointVector a = randomConfig(rng);
    JointVector dq;
    for (int j = 0; j < kNumJoints; ++j) dq[j] = std::uniform_real_distribution<double>(-0.6, 0.6)(rng);
    const JointVector b = a + dq;
    checker.regionOfEdge(a, b, boxes, region, g);
    ASSERT_EQ(region.size(), arm.boxes().size());
    auto inRegion = [&](uint32_t c) {
      const int idx[3] = {
          static_cast<int>(c % static_cast<uint32_t>(g.dims().x())),
          static_cast<int>(c / static_cast<uint32_t>(g.dims().x()) % static_cast<uint32_t>(g.dims().y())),
          static_cast<int>(c / static_cast<uint32_t>(g.dims().x() * g.dims().y()))};
      for (const CellRange& r : region) {
        bool in = true;
        for (int axis = 0; axis < 3; ++axis) in = in && idx[axis] >= r.lo[axis] && idx[axis] <= r.hi[axis];
        if (in) return true;
      }
      return false;
    };
    // Some occupancy near the edge (a few cells of its region) and elsewhere.
    OccupancyGrid occ(g);
    std::vector<uint32_t> inside, outside;
    for (int draw = 0; draw < 6000; ++draw) {
      const uint32_t c = any_cell(rng);
      (inRegion(c) ? inside : outside).push_back(c);
    }
    if (inside.size() < 4) continue;
    occ.setOccupied({inside.begin(), inside.begin() + static_cast<long>(trial % 4)});
    for (double guard : {0.0, config.max_sample_motion_m / 4.0}) {
      OccupancyGrid more = occ;
      const EdgeChecker::Verdict before = checker.checkEdge(a, b, more, boxes, guard);
      free_before += before == EdgeChecker::Verdict::kFree;
      more.setOccupied(outside);
      outside_tested += !outside.empty();
      EXPECT_EQ(checker.checkEdge(a, b, more, boxes, guard), before) << "edge " << trial << " guard " << guard;
      more.setOccupied(inside);
      changed_by_inside += checker.checkEdge(a, b, more, boxes, guard) != before;
    }
  }
  EXPECT_GT(outside_tested, 60);
  EXPECT_GT(free_before, 40);
  EXPECT_GT(changed_by_inside, 20);
}

}  // namespace
}  // namespace leaf_probe
