// The accuracy test's scoring, statistics and face extraction on synthetic data of known truth.
#include "leaf_probe/probing/accuracy_test.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace leaf_probe {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

TEST(AccuracyStatistics, MeanAndStudentInterval) {
  // Three values 1, 2, 3: mean 2, sd 1, t(2) = 4.303 -> half-width 4.303 / sqrt(3).
  const MeanCi m = meanCi95({1.0, 2.0, 3.0});
  EXPECT_EQ(m.n, 3u);
  EXPECT_NEAR(m.mean, 2.0, 1e-12);
  EXPECT_NEAR(m.ci95, 4.303 / std::sqrt(3.0), 1e-9);
  // Many values: the interval approaches 1.96 sd / sqrt(n).
  std::vector<double> many(200, 0.0);
  for (size_t i = 0; i < many.size(); ++i) many[i] = (i % 2) ? 1.0 : -1.0;
  const MeanCi big = meanCi95(many);
  EXPECT_NEAR(big.mean, 0.0, 1e-12);
  const double sd = std::sqrt(200.0 / 199.0);
  EXPECT_NEAR(big.ci95, 1.96 * sd / std::sqrt(200.0), 1e-9);
}

TEST(AccuracyStatistics, TooFewValuesGiveNoInterval) {
  const MeanCi one = meanCi95({0.7});
  EXPECT_NEAR(one.mean, 0.7, 1e-12);
  EXPECT_TRUE(std::isnan(one.ci95));
  const MeanCi none = meanCi95({});
  EXPECT_TRUE(std::isnan(none.mean));
  EXPECT_EQ(none.n, 0u);
  EXPECT_NEAR(studentT95(1), 12.706, 1e-9);
  EXPECT_NEAR(studentT95(30), 2.042, 1e-9);
}

TEST(AccuracyScoring, KnownOffsetsAndTilt) {
  FaceTruth face;
  face.centroid_m = Eigen::Vector3d(0.8, 0.1, 0.05);
  face.normal = Eigen::Vector3d(0.0, -std::sin(30 * kDegToRad), std::cos(30 * kDegToRad));
  const double standoff = 0.006;
  ProbeTruth probe;
  // Exactly in place, axis along the inward normal: no error.
  probe.tip_m = face.centroid_m + standoff * face.normal;
  probe.axis = -face.normal;
  ProbeErrors e = scoreProbe(probe, face, standoff);
  EXPECT_NEAR(e.position_m, 0.0, 1e-12);
  EXPECT_NEAR(e.angle_deg, 0.0, 1e-6);
  // Shifted 0.3 mm in the face plane and 0.4 mm along the normal: 0.5 mm; axis tilted 0.25 deg.
  const Eigen::Vector3d in_plane = Eigen::Vector3d::UnitX();
  probe.tip_m += 0.0003 * in_plane + 0.0004 * face.normal;
  probe.axis = Eigen::AngleAxisd(0.25 * kDegToRad, in_plane) * (-face.normal);
  e = scoreProbe(probe, face, standoff);
  EXPECT_NEAR(e.position_m, 0.0005, 1e-12);
  EXPECT_NEAR(e.angle_deg, 0.25, 1e-9);
}

/// Points of a block's visible surfaces as a scanner above sees them on a 1 mm grid: the square face (and, when
/// slanted, the side strip facing up), jittered in-plane by a fixed seed.
std::vector<Eigen::Vector3f> blockScan(const Isometry& T_face, double size, double thickness, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.0003, 0.0003);
  std::vector<Eigen::Vector3f> points;
  const double h = 0.5 * size;
  for (double a = -h; a <= h + 1e-9; a += 0.001) {
    for (double b = -h; b <= h + 1e-9; b += 0.001) {
      const double ja = std::clamp(a + jitter(rng), -h, h), jb = std::clamp(b + jitter(rng), -h, h);
      points.push_back((T_face * Eigen::Vector3d(ja, jb, 0.0)).cast<float>());
    }
  }
  // Every side face whose normal points up is also seen: a strip of thickness x size.
  for (int side = 0; side < 4; ++side) {
    const Eigen::Vector3d kSides[4] = {Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                       -Eigen::Vector3d::UnitY()};
    const Eigen::Vector3d n_local = kSides[side];
    if ((T_face.linear() * n_local).z() <= 0.05) continue;
    for (double along = -h; along <= h + 1e-9; along += 0.001) {
      for (double depth = 0.001; depth <= thickness + 1e-9; depth += 0.001) {
        const Eigen::Vector3d local = side < 2 ? Eigen::Vector3d(n_local.x() * h, along, -depth)
                                               : Eigen::Vector3d(along, n_local.y() * h, -depth);
        points.push_back((T_face * local).cast<float>());
      }
    }
  }
  return points;
}

class FaceExtraction : public ::testing::TestWithParam<AccuracyOrientation> {};

TEST_P(FaceExtraction, FindsTheTrueCentroidAndNormal) {
  AccuracyTestConfig config;
  const Isometry nominal = nominalFacePose(config, GetParam());
  // The block really stands 2 mm off and 0.6 deg turned from where it was meant to be.
  Isometry truth = nominal;
  truth.linear() = Eigen::AngleAxisd(0.6 * kDegToRad, Eigen::Vector3d(1, 2, 3).normalized()) * nominal.linear();
  truth.translation() += Eigen::Vector3d(0.002, -0.0015, 0.001);
  const auto points = blockScan(truth, config.face_size_m, config.block_thickness_m, 5);
  auto face = extractFace(points, nominal, config);
  ASSERT_TRUE(face.ok()) << face.error();
  EXPECT_LT((face->centroid - truth.translation()).norm(), 0.0003) << GetParam().name();
  EXPECT_LT(std::acos(std::min(1.0, face->normal.dot(truth.linear().col(2)))) / kDegToRad, 0.05) << GetParam().name();
  EXPECT_NEAR(face->size_m.x(), config.face_size_m, 0.002);
  EXPECT_NEAR(face->size_m.y(), config.face_size_m, 0.002);
  // The face's points are its inliers, the side strips (1 mm and more below the rim) are not.
  const size_t face_points = 91 * 91;
  EXPECT_LE(face->inliers, face_points);
  EXPECT_GE(face->inliers, static_cast<size_t>(0.98 * face_points));
}

INSTANTIATE_TEST_SUITE_P(Orientations, FaceExtraction,
                         ::testing::Values(AccuracyOrientation{'x', 0.0}, AccuracyOrientation{'x', 60.0},
                                           AccuracyOrientation{'x', -30.0}, AccuracyOrientation{'y', 60.0},
                                           AccuracyOrientation{'y', -60.0}),
                         [](const auto& info) {
                           std::string n = info.param.name();
                           for (char& c : n) c = (c == '+') ? 'p' : (c == '-') ? 'm' : c;
                           return n;
                         });

TEST(FaceExtractionErrors, TooFewPointsOrNoPlaneNearTheNominal) {
  AccuracyTestConfig config;
  const Isometry nominal = nominalFacePose(config, {'x', 0.0});
  std::vector<Eigen::Vector3f> few(100, Eigen::Vector3f(0.85f, 0.0f, 0.0f));
  EXPECT_FALSE(extractFace(few, nominal, config).ok());
  // A face turned 45 deg away from its nominal orientation is not taken for it.
  Isometry turned = nominal;
  turned.linear() = Eigen::AngleAxisd(45 * kDegToRad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  auto face = extractFace(blockScan(turned, config.face_size_m, 0.001, 2), nominal, config);
  ASSERT_FALSE(face.ok());
  EXPECT_NE(face.error().find("no plane"), std::string::npos) << face.error();
}

TEST(AccuracyReportOutput, StatisticsJsonAndUnprobedItems) {
  AccuracyReport report;
  OrientationResult level;
  level.orientation = {'x', 0.0};
  for (double mm : {0.1, 0.2, 0.3}) {
    AccuracyTrial t;
    t.errors = ProbeErrors{mm * 1e-3, mm};
    level.trials.push_back(t);
  }
  OrientationResult steep;
  steep.orientation = {'y', -60.0};
  AccuracyTrial failed;
  failed.error = "unreachable: no IK solution";
  steep.trials = {failed, failed, failed};
  report.orientations = {level, steep};
  summarizeAccuracy(report);
  EXPECT_NEAR(report.orientations[0].position_mm.mean, 0.2, 1e-9);
  EXPECT_EQ(report.orientations[0].probed, 3u);
  EXPECT_EQ(report.orientations[1].probed, 0u);
  EXPECT_EQ(report.orientations[1].error, "unreachable: no IK solution");
  EXPECT_EQ(report.position_mm.n, 3u);
  const std::string json = accuracyJson(report);
  EXPECT_NE(json.find("\"orientations\": ["), std::string::npos);
  EXPECT_NE(json.find("{\"axis\": \"x\", \"angle_deg\": 0, \"repeats\": 3, \"position_error_mm\": {\"mean\": 0.2, "),
            std::string::npos)
      << json;
  EXPECT_NE(json.find("\"axis\": \"y\", \"angle_deg\": -60"), std::string::npos);
  EXPECT_NE(json.find("\"position_error_mm\": {\"mean\": null, \"ci95\": null}"), std::string::npos) << json;
  EXPECT_NE(json.find("\"overall\": {\"position_error_mm\": {\"mean\": 0.2"), std::string::npos) << json;
  const std::string table = formatAccuracyTable(report);
  EXPECT_NE(table.find("y-60         0/3     not probed: unreachable"), std::string::npos) << table;
}

TEST(AccuracyOrientationText, ParsesAndNames) {
  auto o = parseOrientation("y-60");
  ASSERT_TRUE(o.ok());
  EXPECT_EQ(o->axis, 'y');
  EXPECT_DOUBLE_EQ(o->angle_deg, -60.0);
  EXPECT_EQ(o->name(), "y-60");
  EXPECT_EQ(parseOrientation("x+30")->name(), "x+30");
  EXPECT_EQ(parseOrientation("x0")->name(), "x0");
  EXPECT_FALSE(parseOrientation("z30").ok());
  EXPECT_FALSE(parseOrientation("x30deg").ok());
  EXPECT_FALSE(parseOrientation("x95").ok());
}

}  // namespace
}  // namespace leaf_probe
