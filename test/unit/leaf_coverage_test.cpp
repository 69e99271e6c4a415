#include "leaf_probe/sim/leaf_coverage.h"

#include <gtest/gtest.h>

#include <cmath>

namespace leaf_probe {
namespace {

/// A flat square leaf sheet of side `side_m` centred at `centre`, tilted `tilt_deg` about the x axis.
void addLeaf(Scene& scene, const Eigen::Vector3d& centre, double side_m, double tilt_deg, int leaf) {
  const LabelId label = static_cast<LabelId>(scene.labels.size());
  scene.labels.push_back({SurfaceKind::kLeaf, 0, leaf, "plant0/leaf" + std::to_string(leaf)});
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(tilt_deg * M_PI / 180.0, Eigen::Vector3d::UnitX()).matrix();
  constexpr int kN = 9;  // 8 x 8 cells, 128 triangles
  std::vector<Eigen::Vector3f> grid;
  for (int r = 0; r < kN; ++r) {
    for (int c = 0; c < kN; ++c) {
      const Eigen::Vector3d local(side_m * (c / (kN - 1.0) - 0.5), side_m * (r / (kN - 1.0) - 0.5), 0.0);
      grid.push_back((centre + turn * local).cast<float>());
    }
  }
  scene.mesh.addGrid(grid, kN, kN, label);
}

/// Scan points every 1 mm over the part of a horizontal leaf at `centre` with x below `x_max`.
std::vector<Eigen::Vector3d> scanOf(const Eigen::Vector3d& centre, double side_m, double x_max) {
  std::vector<Eigen::Vector3d> out;
  for (double x = -side_m / 2; x <= side_m / 2 + 1e-9; x += 0.001) {
    for (double y = -side_m / 2; y <= side_m / 2 + 1e-9; y += 0.001) {
      if (centre.x() + x < x_max) out.push_back(centre + Eigen::Vector3d(x, y, 0.0));
    }
  }
  return out;
}

class LeafCoverageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_.labels.push_back({SurfaceKind::kFloor, -1, -1, "floor"});
    addLeaf(scene_, big_, 0.04, 0.0, 0);     // 16 cm^2
    addLeaf(scene_, small_, 0.02, 0.0, 1);   // 4 cm^2: under the 10 cm^2 the figures count
    addLeaf(scene_, steep_, 0.04, 60.0, 2);  // 16 cm^2, slanted 60 deg
    scene_.plant_count = 1;
    auto truth = GroundTruth::create(scene_);
    ASSERT_TRUE(truth.ok()) << truth.error();
    truth_ = std::move(*truth);
  }
  Scene scene_;
  std::unique_ptr<GroundTruth> truth_;
  const Eigen::Vector3d big_{0.8, 0.0, 0.1}, small_{0.8, 0.2, 0.1}, steep_{0.8, -0.2, 0.1};
};

TEST_F(LeafCoverageTest, SeenAreaIsTheScannedPartOfTheLeaves) {
  JobCoverageInput job;
  job.scan_points = scanOf(big_, 0.04, big_.x());  // the half of the big leaf with x below its centre
  const LeafCoverageScore half = scoreLeafCoverage(scene_, *truth_, job);
  EXPECT_TRUE(half.scored);
  EXPECT_NEAR(half.leaf_area_m2, 36e-4, 1e-6);
  // Half of 16 cm^2, and the samples within 3 mm beyond the scan's edge: 8 + 4 x 0.3 cm^2 at most.
  EXPECT_GT(half.leaf_area_seen_m2, 8e-4);
  EXPECT_LT(half.leaf_area_seen_m2, 9.3e-4);
  job.scan_points = scanOf(big_, 0.04, 10.0);
  const std::vector<Eigen::Vector3d> small_scan = scanOf(small_, 0.02, 10.0);
  job.scan_points.insert(job.scan_points.end(), small_scan.begin(), small_scan.end());
  const LeafCoverageScore both = scoreLeafCoverage(scene_, *truth_, job);
  EXPECT_NEAR(both.leaf_area_seen_m2, 20e-4, 0.2e-4);
  // Points 5 mm off the sheet see nothing of it.
  for (Eigen::Vector3d& p : job.scan_points) p.z() += 0.005;
  EXPECT_LT(scoreLeafCoverage(scene_, *truth_, job).leaf_area_seen_m2, 1e-6);
}

TEST_F(LeafCoverageTest, LeavesOverTheSizeWithACandidateAndAProbe) {
  JobCoverageInput job;
  const LeafCoverageScore none = scoreLeafCoverage(scene_, *truth_, job);
  EXPECT_EQ(none.leaves, 2u);  // big and steep; the small one is under 10 cm^2
  EXPECT_EQ(none.leaves_with_candidate, 0u);
  job.candidate_positions = {big_ + Eigen::Vector3d(0.005, 0.0, 0.002), big_, small_,
                             steep_ + Eigen::Vector3d(0.0, 0.0, 0.03)};  // the last one 3 cm above a slanted sheet
  job.probes = {{1, 0.0, 0.5}, {3, 60.0, 1.5}, {3, 61.0, 0.7}, {3, 59.0, 3.0}};
  const LeafCoverageScore score = scoreLeafCoverage(scene_, *truth_, job);
  EXPECT_EQ(score.leaves_with_candidate, 1u);  // two on the big leaf count once; the small leaf is not counted
  EXPECT_EQ(score.leaves_probed, 2u);          // labels 1 (the big leaf) and 3 (the steep one)
  EXPECT_EQ(score.steep_probes, 3u);
  EXPECT_DOUBLE_EQ(score.steep_angle_error_median_deg, 1.5);
  EXPECT_DOUBLE_EQ(score.steep_angle_error_max_deg, 3.0);
}

TEST_F(LeafCoverageTest, AProbedAttemptIsScoredWithTheSlantOfTheTrueLeafAtItsTarget) {
  ProbeAttempt attempt;
  attempt.outcome = ProbeOutcome::kProbed;
  attempt.target_m = steep_;
  attempt.angle_error_deg = 0.8;
  const auto steep = scoredProbe(*truth_, 3, attempt);
  ASSERT_TRUE(steep.has_value());
  EXPECT_EQ(steep->leaf, 3u);  // the leaf under the tip, as the caller found it
  EXPECT_NEAR(steep->slant_deg, 60.0, 0.1);
  EXPECT_DOUBLE_EQ(steep->angle_error_deg, 0.8);
  attempt.target_m = big_;
  ASSERT_TRUE(scoredProbe(*truth_, 1, attempt).has_value());
  EXPECT_NEAR(scoredProbe(*truth_, 1, attempt)->slant_deg, 0.0, 0.1);
  // Not counted: a target 1 cm off every leaf, an attempt without an angle error, one not probed.
  attempt.target_m = big_ + Eigen::Vector3d(0.0, 0.0, 0.01);
  EXPECT_FALSE(scoredProbe(*truth_, 1, attempt).has_value());
  attempt.target_m = big_;
  attempt.angle_error_deg.reset();
  EXPECT_FALSE(scoredProbe(*truth_, 1, attempt).has_value());
  attempt.angle_error_deg = 0.8;
  attempt.outcome = ProbeOutcome::kUnreachable;
  EXPECT_FALSE(scoredProbe(*truth_, 1, attempt).has_value());
}

TEST(LeafCoverageCollector, GathersEachPlantsScanAndCandidatesThenCallsTheObserver) {
  JobCoverageInput coverage;
  int observed = 0;
  const auto collect = coverageCollector(coverage, [&observed](const PlantResult&) { ++observed; });
  PlantResult plant;
  plant.segmentation.cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  plant.segmentation.cloud->push_back(pcl::PointXYZ(0.1f, 0.2f, 0.3f));
  plant.segmentation.cloud->push_back(pcl::PointXYZ(0.4f, 0.5f, 0.6f));
  ProbeTarget candidate;
  candidate.position = Eigen::Vector3d(0.7, 0.8, 0.9);
  plant.segmentation.candidates = {candidate};
  collect(plant);
  collect(plant);
  EXPECT_EQ(observed, 2);
  ASSERT_EQ(coverage.scan_points.size(), 4u);
  EXPECT_NEAR((coverage.scan_points[1] - Eigen::Vector3d(0.4, 0.5, 0.6)).norm(), 0.0, 1e-6);
  ASSERT_EQ(coverage.candidate_positions.size(), 2u);
  EXPECT_EQ(coverage.candidate_positions[0], candidate.position);
  PlantResult without_cloud;  // a plant whose segmentation failed: nothing to gather, the observer still hears it
  coverageCollector(coverage, nullptr)(without_cloud);
  EXPECT_EQ(coverage.scan_points.size(), 4u);
}

}  // namespace
}  // namespace leaf_probe
