#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/common/package_paths.h"

#include <gtest/gtest.h>
#include <pcl/filters/voxel_grid.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <tuple>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/voxel_neighbours.h"

namespace leaf_probe {
namespace {

constexpr double kScanRateHz = 2000.0;
constexpr int kPointsPerLine = 800;
constexpr double kHalfFanRad = 0.35;  // ~ the LJ-V7300 fan: 0.11 m wide near, 0.24 m far

// A known plane n . p = offset in base_link, ~0.3 m below the scanner.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d(0.1, -0.2, 1.0).normalized();
  double offset = -0.30;
};

SweepAssemblerConfig testConfig() {
  SweepAssemblerConfig config;
  config.T_flange_scanner.linear() << 0, 1, 0, -1, 0, 0, 0, 0, 1;  // world facts
  config.T_flange_scanner.translation() = Eigen::Vector3d(0.076, 0.0, 0.094);
  return config;
}

SweepMotion testMotion() {
  SweepMotion motion;
  motion.T_base_flange_start = Isometry::Identity();
  motion.T_base_flange_start.linear() = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();  // flange z looks down
  motion.T_base_flange_start.translation() = Eigen::Vector3d(0.7, -0.1, 0.09);
  motion.direction_base = Eigen::Vector3d::UnitX();
  motion.length_m = 0.12;
  motion.speed_mps = 0.1;
  motion.accel_mps2 = 1.0;
  motion.decel_mps2 = 0.8;
  return motion;
}

Isometry flangeAt(const SweepMotion& motion, double t) {
  Isometry T = motion.T_base_flange_start;
  T.pretranslate(sweepDisplacement(motion, t) * motion.direction_base.normalized());
  return T;
}

// One profile of the plane seen from T_base_flange: rays of the laser fan in the scanner's x-z plane.
ScanProfile profileOf(const Plane& plane, const Isometry& T_base_scanner, int64_t index, double noise_m,
                      std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, noise_m);
  ScanProfile profile;
  profile.line_index = index;
  profile.stamp_s = static_cast<double>(index) / kScanRateHz;
  const Eigen::Vector3d origin = T_base_scanner.translation();
  for (int i = 0; i < kPointsPerLine; ++i) {
    const double alpha = -kHalfFanRad + 2.0 * kHalfFanRad * i / (kPointsPerLine - 1);
    const Eigen::Vector3d ray_scanner(std::sin(alpha), 0.0, std::cos(alpha));
    const Eigen::Vector3d ray = T_base_scanner.linear() * ray_scanner;
    const double t = (plane.offset - plane.normal.dot(origin)) / plane.normal.dot(ray);
    profile.points.push_back(((t + noise(rng)) * ray_scanner).cast<float>());
  }
  return profile;
}

std::vector<ScanProfile> sweepOf(const Plane& plane, const SweepMotion& motion, const SweepAssemblerConfig& config,
                                 double duration_s, double noise_m = 5e-6) {
  std::mt19937 rng(3);
  std::vector<ScanProfile> profiles;
  const int64_t lines = static_cast<int64_t>(duration_s * kScanRateHz);
  for (int64_t n = 0; n < lines; ++n) {
    const Isometry T_base_scanner = flangeAt(motion, n / kScanRateHz) * config.T_flange_scanner;
    profiles.push_back(profileOf(plane, T_base_scanner, n, noise_m, rng));
  }
  return profiles;
}

struct Fit {
  Eigen::Vector3d normal;
  double offset;
  double rms;
};

Fit fitPlane(const pcl::PointCloud<pcl::PointXYZ>& cloud) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : cloud) mean += p.getVector3fMap().cast<double>();
  mean /= cloud.size();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : cloud) {
    const Eigen::Vector3d d = p.getVector3fMap().cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov / cloud.size());
  Eigen::Vector3d n = solver.eigenvectors().col(0);
  if (n.z() < 0) n = -n;
  return {n, n.dot(mean), std::sqrt(solver.eigenvalues()(0))};
}

TEST(SweepDisplacement, FollowsTheTrapezoidalProfile) {
  SweepMotion m = testMotion();                             // v 0.1, a 1.0, d 0.8, L 0.12
  const double t_a = 0.1;                                   // v / a
  const double t_d = t_a + (0.12 - 0.005 - 0.00625) / 0.1;  // + (L - v^2/2a - v^2/2d) / v
  EXPECT_DOUBLE_EQ(sweepDisplacement(m, -1.0), 0.0);
  EXPECT_NEAR(sweepDisplacement(m, 0.05), 0.5 * 1.0 * 0.05 * 0.05, 1e-12);
  EXPECT_NEAR(sweepDisplacement(m, 0.5), 0.1 * (0.5 - t_a / 2), 1e-12);  // Eq. 1, constant speed
  EXPECT_NEAR(sweepDisplacement(m, t_d + 0.05), 0.1 * (t_d - t_a / 2) + 0.1 * 0.05 - 0.5 * 0.8 * 0.05 * 0.05, 1e-12);
  EXPECT_DOUBLE_EQ(sweepDisplacement(m, 100.0), 0.12);
  // Continuous and monotonic everywhere.
  double previous = 0.0;
  for (double t = 0.0; t < 2.0; t += 1e-4) {
    const double s = sweepDisplacement(m, t);
    EXPECT_GE(s, previous - 1e-15);
    EXPECT_LE(s - previous, 0.1 * 1e-4 + 1e-12);
    previous = s;
  }
  // Too short for full speed: triangular profile still ends at L.
  m.length_m = 0.004;
  EXPECT_NEAR(sweepDisplacement(m, 10.0), 0.004, 1e-15);
  EXPECT_LT(sweepDisplacement(m, 0.05), 0.004);
}

TEST(SweepAssembler, SpeedProfileRecoversAKnownPlane) {
  const Plane plane;
  const SweepAssemblerConfig config = testConfig();
  const SweepMotion motion = testMotion();
  const auto profiles = sweepOf(plane, motion, config, sweepDuration(motion));
  const auto result = SweepAssembler(config).assemble(profiles, motion);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_EQ(result->lines_used, profiles.size());
  size_t in_range = 0;
  for (const auto& profile : profiles) {
    for (const auto& q : profile.points) in_range += q.z() >= config.min_range_m && q.z() <= config.max_range_m;
  }
  EXPECT_GT(in_range, profiles.size() * kPointsPerLine * 99 / 100);
  EXPECT_EQ(result->raw_points, in_range);
  EXPECT_TRUE(result->warnings.empty()) << result->warnings.front();
  const Fit fit = fitPlane(*result->cloud);
  EXPECT_LT(std::acos(std::min(1.0, fit.normal.dot(plane.normal))), 0.05 * M_PI / 180.0);
  EXPECT_NEAR(fit.offset, plane.offset, 1e-4);
  EXPECT_LT(fit.rms, 3e-4);  // voxel centroids of a tilted plane
  // The cloud spans the sweep length (plus the fan width along nothing else) along x.
  float x_min = 1e9f, x_max = -1e9f;
  for (const auto& p : *result->cloud) {
    x_min = std::min(x_min, p.x);
    x_max = std::max(x_max, p.x);
  }
  EXPECT_NEAR(x_max - x_min, motion.length_m, 0.003);
  // At most one point per 1 mm voxel.
  // At most one point per 1 mm voxel (keys computed like pcl::VoxelGrid does).
  const float inverse = 1.0f / 0.001f;
  std::set<std::tuple<int, int, int>> voxels;
  for (const auto& p : *result->cloud) {
    voxels.insert({static_cast<int>(std::floor(p.x * inverse)), static_cast<int>(std::floor(p.y * inverse)),
                   static_cast<int>(std::floor(p.z * inverse))});
  }
  // PCL averages in float: a centroid within ~1 um of a voxel border may land in the neighbour voxel.
  EXPECT_GT(voxels.size(), result->cloud->size() * 999 / 1000);
}

TEST(SweepAssembler, MeasuredPosesGiveTheSameCloud) {
  const Plane plane;
  SweepAssemblerConfig config = testConfig();
  config.placement = "measured_poses";
  const SweepMotion motion = testMotion();
  const auto profiles = sweepOf(plane, motion, config, 1.4);
  std::vector<StampedPose> poses;
  for (double t = -0.01; t < 1.42; t += 1.0 / 125.0) poses.push_back({t, flangeAt(motion, t)});
  std::reverse(poses.begin(), poses.end());  // any order is accepted
  const SweepAssembler assembler(config);
  EXPECT_EQ(assembler.placement(), SweepPlacement::kMeasuredPoses);
  const auto result = assembler.assemble(profiles, poses);
  ASSERT_TRUE(result.ok()) << result.error();
  const Fit fit = fitPlane(*result->cloud);
  EXPECT_LT(std::acos(std::min(1.0, fit.normal.dot(plane.normal))), 0.05 * M_PI / 180.0);
  EXPECT_NEAR(fit.offset, plane.offset, 1e-4);
  // Interpolating 125 Hz poses along a trapezoid is exact in the constant-speed phase: same voxels as Eq. 1.
  const auto reference = SweepAssembler(testConfig()).assemble(profiles, motion);
  ASSERT_TRUE(reference.ok());
  EXPECT_NEAR(static_cast<double>(result->cloud->size()), static_cast<double>(reference->cloud->size()),
              0.01 * reference->cloud->size());
}

/// A plane swept with measured-pose placement, its line stamps given 0.4 periods of jitter (0.2 ms at 2 kHz).
std::vector<ScanProfile> jitteredSweep(const SweepAssemblerConfig& config, const SweepMotion& motion, unsigned seed) {
  auto profiles = sweepOf(Plane(), motion, config, 1.4);
  std::mt19937 rng(seed);
  std::normal_distribution<double> jitter(0.0, 0.4 / config.scan_rate_hz);
  for (ScanProfile& p : profiles) p.stamp_s += jitter(rng);
  return profiles;
}

SweepAssemblerConfig measuredPosesConfig() {
  SweepAssemblerConfig config = testConfig();
  config.placement = "measured_poses";
  return config;
}

TEST(SweepAssembler, MissingLinesAreCountedDespiteStampJitter) {
  // Stamps from a driver that stamps on receipt: 0.4 periods of jitter (0.2 ms at 2 kHz). No line is lost, then a
  // burst of 100 is.
  const SweepAssemblerConfig config = measuredPosesConfig();
  const SweepMotion motion = testMotion();
  auto profiles = jitteredSweep(config, motion, 5);
  std::vector<StampedPose> poses;
  for (double t = -0.01; t < 1.42; t += 1.0 / 125.0) poses.push_back({t, flangeAt(motion, t)});
  const SweepAssembler assembler(config);
  const auto whole = assembler.assemble(profiles, poses);
  ASSERT_TRUE(whole.ok()) << whole.error();
  EXPECT_EQ(whole->missing_lines, 0u);
  for (const std::string& w : whole->warnings) EXPECT_EQ(w.find("missing"), std::string::npos) << w;
  profiles.erase(profiles.begin() + 1000, profiles.begin() + 1100);
  const auto gap = assembler.assemble(profiles, poses);
  ASSERT_TRUE(gap.ok()) << gap.error();
  EXPECT_NEAR(static_cast<double>(gap->missing_lines), 100.0, 2.0);
  // Line indices count exactly (speed-profile placement).
  const auto by_index = SweepAssembler(testConfig()).assemble(profiles, motion);
  ASSERT_TRUE(by_index.ok()) << by_index.error();
  EXPECT_EQ(by_index->missing_lines, 100u);
}

bool hasWarning(const AssembledSweep& sweep, const std::string& text) {
  return std::any_of(sweep.warnings.begin(), sweep.warnings.end(),
                     [&](const std::string& w) { return w.find(text) != std::string::npos; });
}

TEST(SweepAssembler, StampJitterIsSortedWithoutAWarningButLateLinesAreNamed) {
  // A sensor's stamps with 0.4 periods of jitter, and the flange poses looked up at each line's stamp in the order the
  // lines came (as sweep_assembler_node does): both step back now and then. That is the sensor's jitter, not news.
  const SweepAssemblerConfig config = measuredPosesConfig();
  const SweepMotion motion = testMotion();
  auto profiles = jitteredSweep(config, motion, 11);
  auto posesAtStamps = [&](const std::vector<ScanProfile>& lines) {
    std::vector<StampedPose> poses;
    for (const ScanProfile& p : lines) poses.push_back({p.stamp_s, flangeAt(motion, p.stamp_s)});
    return poses;
  };
  // Two lines whose jittered stamps meet to the last digit of a double (as they do about once in 7000 lines at
  // epoch seconds): two lines, not one delivered twice.
  profiles[701].stamp_s = profiles[700].stamp_s;
  size_t backwards = 0;
  for (size_t i = 1; i < profiles.size(); ++i) backwards += profiles[i].stamp_s < profiles[i - 1].stamp_s ? 1 : 0;
  ASSERT_GT(backwards, 50u);  // the case is real: ~4 % of the steps go back
  const SweepAssembler assembler(config);
  const auto jittered = assembler.assemble(profiles, posesAtStamps(profiles));
  ASSERT_TRUE(jittered.ok()) << jittered.error();
  EXPECT_TRUE(jittered->warnings.empty()) << jittered->warnings.front();
  EXPECT_EQ(jittered->lines_used, profiles.size());

  // Twenty lines delivered 10 periods late: they are named, sorted in, and used.
  auto late = profiles;
  std::rotate(late.begin() + 500, late.begin() + 520, late.begin() + 530);
  const auto sorted = assembler.assemble(late, posesAtStamps(late));
  ASSERT_TRUE(sorted.ok()) << sorted.error();
  EXPECT_TRUE(hasWarning(*sorted, "arrived out of order"));
  EXPECT_TRUE(hasWarning(*sorted, "flange poses were out of order"));
  EXPECT_EQ(sorted->lines_used, profiles.size());
  EXPECT_EQ(sorted->cloud->size(), jittered->cloud->size());
}

TEST(SweepAssembler, TheCalibratedTimeOffsetPlacesLinesWhereTheyWereTaken) {
  // One line stamped 0.5 s into the sweep but taken 4 ms later: both placements put it at the pose of 0.504 s.
  SweepAssemblerConfig config = testConfig();
  config.time_offset_s = 0.004;
  const SweepMotion motion = testMotion();
  ScanProfile line;
  line.line_index = static_cast<int64_t>(0.5 * config.scan_rate_hz);
  line.stamp_s = 0.5;
  line.points = {Eigen::Vector3f(0.01f, 0.0f, 0.3f)};
  const Eigen::Vector3d expected =
      flangeAt(motion, 0.504) * config.T_flange_scanner * line.points.front().cast<double>();
  std::vector<StampedPose> poses;
  for (double t = 0.0; t < 1.4; t += 1.0 / 125.0) poses.push_back({t, flangeAt(motion, t)});
  for (const char* placement : {"speed_profile", "measured_poses"}) {
    config.placement = placement;
    const SweepAssembler assembler(config);
    const auto result = assembler.placement() == SweepPlacement::kSpeedProfile ? assembler.assemble({line}, motion)
                                                                               : assembler.assemble({line}, poses);
    ASSERT_TRUE(result.ok()) << result.error();
    ASSERT_EQ(result->cloud->size(), 1u);
    EXPECT_LT((result->cloud->front().getVector3fMap().cast<double>() - expected).norm(), 2e-6) << placement;
    // Without the offset the point lies 0.4 mm back along the sweep (0.1 m/s).
    SweepAssemblerConfig plain = config;
    plain.time_offset_s = 0.0;
    const SweepAssembler uncalibrated(plain);
    const auto off = assembler.placement() == SweepPlacement::kSpeedProfile ? uncalibrated.assemble({line}, motion)
                                                                            : uncalibrated.assemble({line}, poses);
    ASSERT_TRUE(off.ok());
    EXPECT_GT((off->cloud->front().getVector3fMap().cast<double>() - expected).norm(), 3e-4) << placement;
  }
}

TEST(SweepAssembler, InvalidPointsAreDropped) {
  const Plane plane;
  const SweepAssemblerConfig config = testConfig();
  const SweepMotion motion = testMotion();
  auto profiles = sweepOf(plane, motion, config, 0.2);
  const float inf = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  size_t invalid = 0;
  for (auto& profile : profiles) {
    for (size_t i = 0; i < profile.points.size(); i += 7) {
      profile.points[i] = i % 2 ? Eigen::Vector3f(0.0f, 0.0f, inf) : Eigen::Vector3f(nan, 0.0f, 0.3f);
      ++invalid;
    }
    profile.points.push_back(Eigen::Vector3f(0.0f, 0.0f, 0.6f));  // beyond the 0.445 m range
    ++invalid;
  }
  const auto result = SweepAssembler(config).assemble(profiles, motion);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_EQ(result->raw_points, profiles.size() * (kPointsPerLine + 1) - invalid);
  for (const auto& p : *result->cloud) ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
  EXPECT_LT(fitPlane(*result->cloud).rms, 3e-4);
}

TEST(SweepAssembler, CropBoxLimitsTheCloud) {
  const Plane plane;
  const SweepAssemblerConfig config = testConfig();
  const SweepMotion motion = testMotion();
  CropBox crop;
  crop.min_m = Eigen::Vector3d(0.80, -0.10, -1.0);
  crop.max_m = Eigen::Vector3d(0.85, 0.00, 1.0);
  const auto result = SweepAssembler(config).assemble(sweepOf(plane, motion, config, 1.4), motion, crop);
  ASSERT_TRUE(result.ok()) << result.error();
  for (const auto& p : *result->cloud) {
    ASSERT_TRUE(crop.contains(p.getVector3fMap())) << p;
  }
  EXPECT_GT(result->cloud->size(), 1000u);
}

TEST(SweepAssembler, BadSweepsGiveErrorsOrWarnings) {
  const Plane plane;
  const SweepAssemblerConfig config = testConfig();
  const SweepMotion motion = testMotion();
  const SweepAssembler assembler(config);
  auto empty = assembler.assemble({}, motion);
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.error().find("no profiles"), std::string::npos) << empty.error();

  auto profiles = sweepOf(plane, motion, config, 0.3);
  auto all_invalid = profiles;
  for (auto& p : all_invalid) std::fill(p.points.begin(), p.points.end(), Eigen::Vector3f::Constant(NAN));
  // Lines that saw nothing still observed the space they swept: an empty cloud, a warning, and full coverage.
  auto invalid = assembler.assemble(all_invalid, motion);
  ASSERT_TRUE(invalid.ok()) << invalid.error();
  EXPECT_TRUE(invalid->cloud->empty());
  EXPECT_TRUE(hasWarning(*invalid, "no valid point"));
  EXPECT_EQ(invalid->covered.size(), 1u);

  SweepMotion bad_motion = motion;
  bad_motion.speed_mps = 0.0;
  EXPECT_FALSE(assembler.assemble(profiles, bad_motion).ok());
  EXPECT_FALSE(assembler.assemble(profiles, std::vector<StampedPose>{}).ok());

  const auto reference = assembler.assemble(profiles, motion);
  ASSERT_TRUE(reference.ok());
  EXPECT_TRUE(reference->warnings.empty());

  auto missing = profiles;
  missing.erase(missing.begin() + 100, missing.begin() + 140);
  auto gaps = assembler.assemble(missing, motion);
  ASSERT_TRUE(gaps.ok()) << gaps.error();
  EXPECT_TRUE(hasWarning(*gaps, "40 line(s) missing")) << (gaps->warnings.empty() ? "" : gaps->warnings[0]);
  EXPECT_EQ(gaps->lines_used, profiles.size() - 40);

  // Lines after the motion ended are reported (they all lie on the end pose).
  auto longer = sweepOf(plane, motion, config, sweepDuration(motion) + 0.05);
  auto late = assembler.assemble(longer, motion);
  ASSERT_TRUE(late.ok());
  EXPECT_TRUE(hasWarning(*late, "after the sweep"));

  auto shuffled = profiles;
  std::mt19937 rng(9);
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  shuffled.push_back(shuffled.front());  // a duplicate line
  auto sorted = assembler.assemble(shuffled, motion);
  ASSERT_TRUE(sorted.ok());
  EXPECT_TRUE(hasWarning(*sorted, "out of order"));
  EXPECT_TRUE(hasWarning(*sorted, "duplicate"));
  EXPECT_EQ(sorted->cloud->size(), reference->cloud->size());

  // Measured poses that do not cover the sweep: uncovered lines are dropped with a warning.
  std::vector<StampedPose> poses;
  for (double t = 0.0; t < 0.1; t += 0.008) poses.push_back({t, flangeAt(motion, t)});
  auto partial = assembler.assemble(profiles, poses);
  ASSERT_TRUE(partial.ok()) << partial.error();
  EXPECT_TRUE(hasWarning(*partial, "outside the measured pose interval"));
  EXPECT_LT(partial->lines_used, profiles.size());
}

// Point for point (PCL's order: z slowest, x fastest); centroids may differ in the last bits (summation order).
void expectSameClouds(const pcl::PointCloud<pcl::PointXYZ>& a, const pcl::PointCloud<pcl::PointXYZ>& b, float tol) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_LT((a[i].getVector3fMap() - b[i].getVector3fMap()).norm(), tol) << "point " << i;
  }
}

pcl::PointCloud<pcl::PointXYZ> pclGrid(const pcl::PointCloud<pcl::PointXYZ>& cloud, float leaf) {
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setLeafSize(leaf, leaf, leaf);
  grid.setInputCloud(cloud.makeShared());
  pcl::PointCloud<pcl::PointXYZ> out;
  grid.filter(out);
  return out;
}

TEST(VoxelGridSafe, EqualsPclsGridWithoutItsIndexLimit) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(0.0f, 0.02f);
  pcl::PointCloud<pcl::PointXYZ> near_cube;
  pcl::PointCloud<pcl::PointXYZ> far_cube;
  for (int i = 0; i < 3000; ++i) near_cube.push_back(pcl::PointXYZ(u(rng) - 0.01f, u(rng), u(rng) - 0.01f));
  for (int i = 0; i < 3000; ++i) far_cube.push_back(pcl::PointXYZ(50.0f + u(rng), 40.0f + u(rng), 30.0f + u(rng)));

  // A grid that fits PCL's index: the same voxels, in the same order, with or without non-finite points.
  auto ours = voxelGridSafe(near_cube, 0.005);
  ASSERT_TRUE(ours.ok());
  const auto pcl_near = pclGrid(near_cube, 0.005f);
  EXPECT_GT(pcl_near.size(), 27u);
  expectSameClouds(**ours, pcl_near, 1e-6f);
  auto with_nan = near_cube;
  with_nan.push_back(pcl::PointXYZ(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f));
  with_nan.push_back(pcl::PointXYZ(0.0f, std::numeric_limits<float>::infinity(), 0.0f));
  auto skipped = voxelGridSafe(with_nan, 0.005);
  ASSERT_TRUE(skipped.ok());
  expectSameClouds(**skipped, pcl_near, 1e-6f);

  // Both cubes: PCL's 32-bit voxel index would overflow, and PCL returns the input unfiltered.
  auto both = near_cube;
  both += far_cube;
  EXPECT_EQ(pclGrid(both, 0.005f).size(), both.size());
  auto ours_both = voxelGridSafe(both, 0.005);
  ASSERT_TRUE(ours_both.ok());
  auto expected = pcl_near;
  expected += pclGrid(far_cube, 0.005f);  // the far cube lies higher: its voxels come after the near cube's
  expectSameClouds(**ours_both, expected, 1e-4f);

  EXPECT_FALSE(voxelGridSafe(near_cube, 0.0).ok());
  EXPECT_FALSE(voxelGridSafe(near_cube, std::numeric_limits<double>::quiet_NaN()).ok());
  near_cube.push_back(pcl::PointXYZ(1e7f, 0.0f, 0.0f));
  auto too_far = voxelGridSafe(near_cube, 0.001);
  ASSERT_FALSE(too_far.ok());
  EXPECT_NE(too_far.error().find("crop first"), std::string::npos) << too_far.error();
}

TEST(InterpolatePose, LinearAndSlerp) {
  Isometry a = Isometry::Identity();
  Isometry b = Isometry::Identity();
  b.translation() = Eigen::Vector3d(1.0, 2.0, 3.0);
  b.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const std::vector<StampedPose> poses{{1.0, a}, {2.0, b}};
  auto mid = interpolatePose(poses, 1.25, 0.0);
  ASSERT_TRUE(mid.ok());
  EXPECT_TRUE(mid->translation().isApprox(Eigen::Vector3d(0.25, 0.5, 0.75)));
  EXPECT_NEAR(Eigen::AngleAxisd(mid->rotation()).angle(), 0.1, 1e-12);
  EXPECT_FALSE(interpolatePose(poses, 2.5, 0.1).ok());
  EXPECT_TRUE(interpolatePose(poses, 2.05, 0.1).ok());
}

TEST(SweepAssemblerConfig, ShippedConfigLoads) {
  auto yaml = loadYamlFile(packageDir() + "/config/perception.yaml");
  ASSERT_TRUE(yaml.ok()) << yaml.error();
  auto config = loadSweepAssemblerConfig((*yaml)["sweep_assembly"], "config/perception.yaml");
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_DOUBLE_EQ(config->scan_rate_hz, kScanRateHz);
  EXPECT_TRUE(config->T_flange_scanner.isApprox(testConfig().T_flange_scanner, 1e-9));
  EXPECT_FALSE(loadSweepAssemblerConfig(YAML::Load("{placement: guess}"), "x.yaml").ok());
  EXPECT_FALSE(loadSweepAssemblerConfig(YAML::Load("{min_range_m: 0.5, max_range_m: 0.4}"), "x.yaml").ok());
  EXPECT_FALSE(loadSweepAssemblerConfig(YAML::Load("{scan_rate: 10}"), "x.yaml").ok());
}

}  // namespace
}  // namespace leaf_probe
