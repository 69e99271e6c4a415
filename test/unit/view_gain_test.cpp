// ViewGainModel: what a candidate profilometer sweep would see of the map the scan has not seen, on synthetic
// scenes of known geometry: a leaf deeper than the line's range, a leaf under a leaf, a leaf the scan already saw.
#include "leaf_probe/perception/view_gain.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace leaf_probe {
namespace {

/// A horizontal square of points (a leaf seen by the Kinect or the scan), `half` m each side of `centre`.
std::vector<Eigen::Vector3d> patch(const Eigen::Vector3d& centre, double half, double spacing) {
  std::vector<Eigen::Vector3d> out;
  for (double x = -half; x <= half + 1e-9; x += spacing) {
    for (double y = -half; y <= half + 1e-9; y += spacing) out.push_back(centre + Eigen::Vector3d(x, y, 0.0));
  }
  return out;
}

/// A sweep along x with the scanner looking straight down from `start`, tilted by `tilt_deg` about x (pivoting
/// on the point `pivot_depth` m below the start).
CandidateSweep downwards(const Eigen::Vector3d& start, double length, double tilt_deg = 0.0, double pivot_depth = 0.3) {
  CandidateSweep s;
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d::UnitY();  // the line runs across the sweep
  R.col(2) = -Eigen::Vector3d::UnitZ();
  R.col(1) = R.col(2).cross(R.col(0));
  s.T_base_scanner.linear() = R;
  s.T_base_scanner.translation() = start;
  const Eigen::Vector3d pivot = start - pivot_depth * Eigen::Vector3d::UnitZ();
  Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
  turn.translate(pivot);
  turn.rotate(Eigen::AngleAxisd(tilt_deg * M_PI / 180.0, Eigen::Vector3d::UnitX()));
  turn.translate(-pivot);
  s.T_base_scanner = turn * s.T_base_scanner;
  s.direction = Eigen::Vector3d::UnitX();
  s.length_m = length;
  return s;
}

const Eigen::Vector3d kRegionMin(-1.0, -1.0, -1.0), kRegionMax(1.0, 1.0, 1.0);

TEST(ViewGainTest, ALeafDeeperThanTheRangeIsSeenOnlyFromALoweredPass) {
  // The scanner 0.25 m over a canopy top at z 0; a leaf 0.25 m under the top lies 0.50 m away: beyond 0.445 m.
  ViewGainModel model(0.01, 0.03, ProfilometerFan());
  const std::vector<Eigen::Vector3d> deep = patch({0.15, 0.0, -0.25}, 0.04, 0.005);
  model.addOccupied(deep);
  model.addTargets(deep, kRegionMin, kRegionMax);
  ASSERT_GT(model.targets(), 50u);
  const size_t from_top = model.predictedTargets(downwards({0.0, 0.0, 0.25}, 0.3));
  const size_t lowered = model.predictedTargets(downwards({0.0, 0.0, 0.17}, 0.3));
  EXPECT_EQ(from_top, 0u);
  EXPECT_GT(lowered, model.targets() / 2);
  // Nearer than the range's start is not seen either: the scanner 0.10 m above the leaf.
  EXPECT_EQ(model.predictedTargets(downwards({0.0, 0.0, -0.15}, 0.3)), 0u);
}

TEST(ViewGainTest, ALeafUnderALeafIsSeenFromTheSideOnly) {
  ViewGainModel model(0.01, 0.03, ProfilometerFan());
  // The upper leaf, scanned, 12 cm over the lower one, which only the Kinect saw; both 12 cm wide.
  const std::vector<Eigen::Vector3d> upper = patch({0.15, 0.0, 0.0}, 0.06, 0.003);
  const std::vector<Eigen::Vector3d> lower = patch({0.15, 0.0, -0.12}, 0.06, 0.005);
  model.addOccupied(upper);
  model.addTargets(lower, kRegionMin, kRegionMax);
  model.markSeen(upper);
  ASSERT_GT(model.targets(), 100u);
  const size_t from_top = model.predictedTargets(downwards({0.0, 0.0, 0.25}, 0.3));
  const size_t tilted = model.predictedTargets(downwards({0.0, 0.0, 0.25}, 0.3, 45.0, 0.37));
  const size_t other_side = model.predictedTargets(downwards({0.0, 0.0, 0.25}, 0.3, -45.0, 0.37));
  std::printf("lower leaf: %zu target voxels, from above %zu, tilted +45 %zu, -45 %zu\n", model.targets(), from_top,
              tilted, other_side);
  EXPECT_EQ(from_top, 0u);
  EXPECT_GT(tilted, 10u);
  EXPECT_GT(other_side, 10u);
}

TEST(ViewGainTest, SpaceNoSensorSawUnderALeafCountsForTheViewsThatReachIt) {
  // A scanned leaf and, under it, a slab of unknown space (its shadow, which the Kinect did not see through either)
  // where a leaf neither map holds may be: the top view cannot reach it, tilted views can, one voxel per ray at most.
  ViewGainModel model(0.01, 0.03, ProfilometerFan());
  const std::vector<Eigen::Vector3d> upper = patch({0.15, 0.0, 0.0}, 0.06, 0.003);
  model.addOccupied(upper);
  model.markSeen(upper);
  std::vector<Eigen::Vector3d> unknown;
  for (double z = -0.16; z <= -0.02 + 1e-9; z += 0.01) {
    const std::vector<Eigen::Vector3d> layer = patch({0.15, 0.0, z}, 0.05, 0.01);
    unknown.insert(unknown.end(), layer.begin(), layer.end());
  }
  const CandidateSweep top = downwards({0.0, 0.0, 0.25}, 0.3);
  const CandidateSweep tilted = downwards({0.0, 0.0, 0.25}, 0.3, 45.0, 0.37);
  ASSERT_EQ(model.predictedTargets(tilted), 0u);  // nothing to see without it: the map has no target
  model.setUnknown(unknown);
  EXPECT_GT(model.unknown(), 1000u);
  EXPECT_EQ(model.predictedTargets(top), 0u);  // the scanned leaf stops every ray first
  const size_t seen = model.predictedTargets(tilted);
  EXPECT_GT(seen, 20u);
  EXPECT_LT(seen, model.unknown() / 2);  // the first unknown voxel along each ray, not the volume behind it
  // Seen since (the shadow shrank to nothing): no view is predicted to add anything.
  model.setUnknown({});
  EXPECT_EQ(model.predictedTargets(tilted), 0u);
}

TEST(ViewGainTest, WhatTheScanSawIsNoTarget) {
  ViewGainModel model(0.01, 0.03, ProfilometerFan());
  const std::vector<Eigen::Vector3d> leaf = patch({0.15, 0.0, 0.0}, 0.05, 0.005);
  model.addTargets(leaf, kRegionMin, kRegionMax);
  const size_t all = model.targets();
  EXPECT_GT(model.predictedTargets(downwards({0.0, 0.0, 0.25}, 0.3)), all / 2);
  // The scan saw half of it (x < 0.15): those voxels stop being targets, the rest stay.
  std::vector<Eigen::Vector3d> half;
  for (const Eigen::Vector3d& p : leaf) {
    if (p.x() < 0.15 - 0.035) half.push_back(p + Eigen::Vector3d(0.0, 0.0, 0.002));
  }
  model.markSeen(half);
  EXPECT_LT(model.targets(), all);
  EXPECT_GT(model.targets(), all / 4);
  // Outside the region nothing is a target.
  ViewGainModel outside(0.01, 0.03, ProfilometerFan());
  outside.addTargets(leaf, Eigen::Vector3d(1.0, 1.0, 1.0), Eigen::Vector3d(2.0, 2.0, 2.0));
  EXPECT_EQ(outside.targets(), 0u);
}

}  // namespace
}  // namespace leaf_probe
