// Coverage of profilometer sweeps: lost lines leave unobserved space that fusion keeps and that becomes obstacle
// points, never free space. Synthetic strips with known gaps.
#include "leaf_probe/perception/scan_coverage.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "../support/synthetic_depth.h"
#include "leaf_probe/geometry/point_grid.h"

namespace leaf_probe {
namespace {

// A pass along base x from x = 0 at height 0.5 m, its line along base y, 0.3 m long, 0.1 m wide.
SweepStrip stripAlongX(double y_m = 0.0) {
  SweepStrip s;
  s.start_m = Eigen::Vector3d(0.0, y_m, 0.5);
  s.direction = Eigen::Vector3d::UnitX();
  s.across = Eigen::Vector3d::UnitY();
  s.length_m = 0.3;
  s.half_width_m = 0.05;
  return s;
}

CoveredStretch stretch(double x0, double x1, double y_m = 0.0) {
  return {Eigen::Vector3d(x0, y_m, 0.5), Eigen::Vector3d(x1, y_m, 0.5)};
}

TEST(SweepStrip, UncoveredIsTheLengthMinusThePaddedStretches) {
  SweepStrip s = stripAlongX();
  s.addCovered({stretch(0.0, 0.1), stretch(0.2, 0.3)}, 0.001);
  const auto gaps = s.uncovered(0.005);
  ASSERT_EQ(gaps.size(), 1u);
  EXPECT_NEAR(gaps[0].first, 0.101, 1e-9);
  EXPECT_NEAR(gaps[0].second, 0.199, 1e-9);
  EXPECT_NEAR(s.uncoveredLength(0.005), 0.098, 1e-9);
  // A second sweep over the same pass fills part of the gap: coverage is the union.
  s.addCovered({stretch(0.05, 0.15)}, 0.001);
  EXPECT_NEAR(s.uncoveredLength(0.005), 0.048, 1e-9);
  // Stretches given end first (the line run the other way) count the same; gaps below min_gap_m are none.
  SweepStrip t = stripAlongX();
  t.addCovered({stretch(0.3, 0.152), stretch(0.148, 0.0)}, 0.001);
  EXPECT_TRUE(t.uncovered(0.005).empty());
  // Nothing placed: the whole pass is unobserved.
  EXPECT_NEAR(stripAlongX().uncoveredLength(0.005), 0.3, 1e-12);
}

TEST(SweepStrip, ObservedIsUnderACoveredStretchWithinTheBand) {
  SweepStrip s = stripAlongX();
  s.addCovered({stretch(0.0, 0.1)}, 0.0);
  EXPECT_TRUE(s.observed({0.05, 0.04, 0.1}));
  EXPECT_FALSE(s.observed({0.05, 0.06, 0.1})) << "beside the band";
  EXPECT_FALSE(s.observed({0.15, 0.0, 0.1})) << "under the gap";
  EXPECT_FALSE(s.observed({-0.01, 0.0, 0.1})) << "before the start";
}

class UnobservedPoints : public ::testing::Test {
 protected:
  void SetUp() override {
    SweepStrip s = stripAlongX();
    s.addCovered({stretch(0.0, 0.1), stretch(0.2, 0.3)}, 0.001);
    coverage.strips.push_back(s);
    coverage.region.min_m = Eigen::Vector3d(-0.03, -0.08, 0.0);
    coverage.region.max_m = Eigen::Vector3d(0.33, 0.08, 0.2);
    // The Kinect saw the canopy at z 0.12 over the gap.
    for (double x = 0.0; x <= 0.3; x += 0.01) kinect.emplace_back(x, 0.0, 0.12);
  }
  PlantCoverage coverage;
  std::vector<Eigen::Vector3d> kinect;
  ScanCoverageConfig config;
};

TEST_F(UnobservedPoints, FillOnlyTheGapUpToJustAboveTheKinectCanopy) {
  const auto points = coverage.unobservedPoints(kinect, config);
  ASSERT_FALSE(points.empty());
  for (const Eigen::Vector3d& p : points) {
    EXPECT_FALSE(coverage.observed(p)) << p.transpose();
    EXPECT_GE(p.x(), 0.101 - config.lattice_m - 1e-9);
    EXPECT_LE(p.x(), 0.199 + config.lattice_m + 1e-9);
    EXPECT_GE(p.z(), coverage.region.min_m.z() - 1e-9);
    EXPECT_LE(p.z(), 0.12 + config.top_margin_m + 1e-9);
  }
  // Every robot box thick enough (inscribed sphere over lattice_m * sqrt(3) / 2) inside the gap hits a point,
  // wherever it is and however it is turned.
  const PointGrid grid(points, 0.05);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> x(0.11, 0.19), y(-0.05, 0.05), z(0.01, 0.13), angle(-M_PI, M_PI);
  for (int i = 0; i < 500; ++i) {
    Obb box;
    box.center = Eigen::Vector3d(x(rng), y(rng), z(rng));
    box.axes = (Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
    box.half_extents_m = Eigen::Vector3d(0.0075, 0.0075, 0.05);
    EXPECT_TRUE(grid.anyInside(box)) << box.center.transpose();
  }
}

TEST_F(UnobservedPoints, ANeighbouringPassThatObservedTheSpaceRemovesThem) {
  const size_t alone = coverage.unobservedPoints(kinect, config).size();
  SweepStrip over = stripAlongX(0.03);
  over.addCovered({stretch(0.0, 0.3, 0.03)}, 0.001);
  coverage.strips.push_back(over);
  const auto points = coverage.unobservedPoints(kinect, config);
  EXPECT_LT(points.size(), alone);
  for (const Eigen::Vector3d& p : points) EXPECT_LT(p.y(), -0.02 + 1e-9) << "the second pass saw y > -0.02";
  // A fully covered plant has none.
  PlantCoverage full;
  full.region = coverage.region;
  SweepStrip s = stripAlongX();
  s.addCovered({stretch(0.0, 0.3)}, 0.001);
  full.strips.push_back(s);
  EXPECT_TRUE(full.unobservedPoints(kinect, config).empty());
}

TEST(FuseScansIntoMap, KeepsKinectPointsWhereNoLineLookedAndBeyondTheRadius) {
  PlantCoverage coverage;
  SweepStrip s = stripAlongX();
  s.addCovered({stretch(0.0, 0.1), stretch(0.2, 0.3)}, 0.001);
  coverage.strips.push_back(s);
  const std::vector<std::vector<Eigen::Vector3f>> scans{{Eigen::Vector3f(0.098f, 0.0f, 0.1f)}};
  const double radius = 0.015;
  const std::vector<Eigen::Vector3d> kinect{
      {0.095, 0.0, 0.1},         // observed, 3 mm from a scanned point: explained, replaced
      {0.105, 0.0, 0.1},         // 7 mm from the scanned point but under the gap: kept
      {0.098, 0.0, 0.1 + 0.02},  // observed, 2 cm away (within the old 27-cell hash's reach): kept
      {0.098, 0.07, 0.1},        // beside the band: no line looked there, kept
  };
  const auto fused = fuseScansIntoMap(kinect, scans, {coverage}, radius);
  ASSERT_EQ(fused.size(), 4u) << "three Kinect points kept + one scanned";
  EXPECT_EQ(fused[0], kinect[1]);
  EXPECT_EQ(fused[1], kinect[2]);
  EXPECT_EQ(fused[2], kinect[3]);
  EXPECT_TRUE(fused[3].isApprox(Eigen::Vector3d(0.098, 0.0, 0.1), 1e-6));
}

// A leaf 0.1 m wide at z 0.2 over a floor at z 0, seen from a scanner 0.5 m up: under the leaf is its shadow and
// unknown; beside it the rays reached the floor, free; a ray that passes under the leaf's edge from the side frees
// what it crossed. Cells of 8 mm, shadows 0.3 m deep.
TEST(ObservedSpace, BehindASurfaceWhatNoRayPassedIsUnknown) {
  ObservedSpace space(0.008, 0.3);
  for (double x = -0.2; x <= 0.2 + 1e-9; x += 0.002) {
    for (double y = -0.05; y <= 0.05 + 1e-9; y += 0.002) {
      const bool leaf = std::abs(x) <= 0.05;
      space.addRay({x, y, 0.5}, {x, y, leaf ? 0.2 : 0.0});
    }
  }
  CoverageRegion region;
  region.min_m = Eigen::Vector3d(-0.2, -0.05, 0.01);
  region.max_m = Eigen::Vector3d(0.2, 0.05, 0.4);
  const std::vector<Eigen::Vector3d> unknown = space.unknownPoints(region);
  ASSERT_FALSE(unknown.empty());
  size_t under_leaf_middle = 0;
  for (const Eigen::Vector3d& p : unknown) {
    EXPECT_LE(std::abs(p.x()), 0.05 + 0.008) << p.transpose();  // only under the leaf
    EXPECT_LT(p.z(), 0.2) << p.transpose();                     // below it, never above
    if (std::abs(p.x()) < 0.04 && p.z() > 0.05 && p.z() < 0.18) ++under_leaf_middle;
  }
  // Under the middle of the leaf every cell is unknown: 10 x 12 columns (x, y) of 8 mm, 16 cells deep.
  EXPECT_GE(under_leaf_middle, 10u * 12u * 16u);
  // A slanted ray from beside the leaf to the floor under it frees the cells it crosses.
  const Eigen::Vector3d origin(0.3, 0.0, 0.3), floor(0.0, 0.0, 0.0);
  space.addRay(origin, floor);
  const std::vector<Eigen::Vector3d> after = space.unknownPoints(region);
  EXPECT_LT(after.size(), unknown.size());
  for (const Eigen::Vector3d& p : after) {
    const Eigen::Vector3d d = (floor - origin).normalized();
    const double along = (p - origin).dot(d);
    if (along > 0.0 && along < (floor - origin).norm() - 0.01) {
      EXPECT_GT((p - (origin + along * d)).norm(), 0.002)
          << "a cell the ray crossed is still unknown: " << p.transpose();
    }
  }
}

// The same kind of leaf (0.12 m square at z 0.2 over a floor) under top-down lines, and a Kinect that looked at it
// from above and from the side (0.6 m out, 0.6 m up): where the side view's rays passed under the leaf, the lines'
// shadow is seen free and no obstacle; under the far edge, hidden from both, it stays unknown.
TEST(ObservedSpace, WhatTheKinectSawFreeUnderALeafIsNotUnknown) {
  const test::Aabb floor{{-1.0, -1.0, -0.05}, {1.0, 1.0, 0.0}};
  const test::Aabb leaf{{-0.06, -0.06, 0.195}, {0.06, 0.06, 0.2}};
  ChamberMapper mapper;
  const PinholeIntrinsics k = test::kinectIntrinsics(0.5);
  for (const Eigen::Vector3d& eye : {Eigen::Vector3d(0.0, 0.0, 0.9), Eigen::Vector3d(0.6, 0.0, 0.6)}) {
    const Isometry T = test::lookAt(eye, {0.0, 0.0, 0.05});
    ASSERT_TRUE(mapper.addView(test::renderBoxes({floor, leaf}, T, k), T, {}).ok());
  }
  auto kinect = KinectSpace::fromOctomapBinary(mapper.octomapBinary());
  ASSERT_TRUE(kinect.ok()) << kinect.error();
  EXPECT_DOUBLE_EQ(kinect->resolution(), mapper.config().octomap.resolution_m);
  EXPECT_TRUE(kinect->seenFree({0.03, 0.0, 0.11}));    // the side view's rays pass the leaf's near edge to the floor
  EXPECT_FALSE(kinect->seenFree({-0.04, 0.0, 0.17}));  // behind the leaf from both eyes: never seen
  EXPECT_FALSE(kinect->seenFree({0.0, 0.0, 0.198}));   // the leaf itself: occupied
  EXPECT_TRUE(kinect->seenFree({0.0, 0.0, 0.4}));      // above it

  ObservedSpace space(0.008, 0.3);
  for (double x = -0.15; x <= 0.15 + 1e-9; x += 0.002) {
    for (double y = -0.05; y <= 0.05 + 1e-9; y += 0.002) {
      space.addRay({x, y, 0.5}, {x, y, leaf.contains({x, y, 0.2}) ? 0.2 : 0.0});
    }
  }
  CoverageRegion region;
  region.min_m = Eigen::Vector3d(-0.15, -0.05, 0.01);
  region.max_m = Eigen::Vector3d(0.15, 0.05, 0.4);
  const std::vector<Eigen::Vector3d> lines_only = space.unknownPoints(region);
  const std::vector<Eigen::Vector3d> with_kinect = space.unknownPoints(region, &*kinect);
  ASSERT_FALSE(with_kinect.empty());
  EXPECT_LT(with_kinect.size(), lines_only.size() * 3 / 4) << with_kinect.size() << " of " << lines_only.size();
  size_t near_edge = 0, far_edge = 0;
  for (const Eigen::Vector3d& p : with_kinect) {
    EXPECT_FALSE(kinect->seenFree(p)) << p.transpose();
    // Above the floor's own 2 cm Kinect cells (occupied: its surface is in them).
    near_edge += p.x() > 0.02 && p.z() > 0.02 && p.z() < 0.12;
    far_edge += p.x() < -0.02 && p.z() > 0.15;
  }
  EXPECT_EQ(near_edge, 0u);
  // Under the far edge every 8 mm cell stays: 5 x 12 columns, 4 cells deep (z 0.152 .. 0.184).
  EXPECT_GE(far_edge, 5u * 12u * 4u);
}

TEST(SweepAssemblerCoverage, ABurstOfLostLinesBreaksTheCoverage) {
  SweepAssemblerConfig config;
  config.scan_rate_hz = 2000.0;
  SweepMotion motion;
  motion.length_m = 0.2;
  motion.speed_mps = 0.1;
  motion.accel_mps2 = motion.decel_mps2 = 0.5;
  std::vector<ScanProfile> profiles;
  const int lines = static_cast<int>(sweepDuration(motion) * config.scan_rate_hz);
  for (int n = 0; n < lines; ++n) {
    if (n >= 1000 && n < 1400) continue;  // 400 lines, 0.2 s at full speed: 20 mm
    ScanProfile p;
    p.line_index = n;
    p.stamp_s = n / config.scan_rate_hz;
    p.points.push_back(Eigen::Vector3f(0.0f, 0.0f, 0.3f));
    profiles.push_back(p);
  }
  const auto result = SweepAssembler(config).assemble(profiles, motion);
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_EQ(result->covered.size(), 2u);
  const double gap_m = (result->covered[1].from_m - result->covered[0].to_m).norm();
  EXPECT_NEAR(gap_m, 0.02, 1e-4);
  EXPECT_NEAR(result->covered[0].from_m.x(), 0.0, 1e-9);
  EXPECT_NEAR(result->covered[1].to_m.x(), 0.2, 1e-3);
}

}  // namespace
}  // namespace leaf_probe
