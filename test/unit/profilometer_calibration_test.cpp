// Planar-constraint profilometer calibration on synthetic plates with a known mount: it must recover the mount
// from a CAD guess several mm and degrees off, converge in few iterations, and refuse degenerate data by name.
#include "leaf_probe/calibration/profilometer_calibration.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

namespace leaf_probe {
namespace {

constexpr double kDeg = M_PI / 180.0;

Isometry pose(const Eigen::Vector3d& t, const Eigen::Vector3d& axis, double angle) {
  Isometry T = Isometry::Identity();
  T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

struct Synthetic {
  Isometry X_true;
  std::vector<PlateObservation> plates;
};

/// Plates with the given normals; each line from a flange pose looking at the plate, its points where the laser
/// plane (scanner x-z) meets the plate, with depth noise.
Synthetic makeData(const std::vector<Eigen::Vector3d>& normals, int lines_per_plate, double noise_m,
                   bool collinear = false, unsigned seed = 5) {
  Synthetic s;
  s.X_true = pose({0.071, -0.004, 0.102}, {0.3, -0.2, 1.0}, -88.0 * kDeg);
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (size_t k = 0; k < normals.size(); ++k) {
    const Eigen::Vector3d n = normals[k].normalized();
    const Eigen::Vector3d c(0.7 + 0.05 * uni(rng), 0.1 * uni(rng), -0.2 + 0.05 * uni(rng));
    const double d = n.dot(c);
    PlateObservation plate;
    for (int j = 0; j < lines_per_plate; ++j) {
      // Scanner looking along -n (tilted up to ~15 deg), rotated about its axis per line.
      const double spin = collinear ? 0.0 : M_PI * j / lines_per_plate;
      Eigen::Vector3d z = -n;
      if (!collinear) z = (z + 0.25 * Eigen::Vector3d(uni(rng), uni(rng), uni(rng))).normalized();
      Eigen::Vector3d x = Eigen::Vector3d::UnitX() - z.x() * z;
      x.normalize();
      Eigen::Matrix3d R;
      R.col(0) = x;
      R.col(1) = z.cross(x);
      R.col(2) = z;
      R = R * Eigen::AngleAxisd(spin, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      Isometry S = Isometry::Identity();
      S.linear() = R;
      const Eigen::Vector3d spot = collinear ? c : c + 0.04 * Eigen::Vector3d(uni(rng), uni(rng), 0.0);
      S.translation() = spot - 0.3 * z;
      ProfileSample line;
      line.T_base_flange = S * s.X_true.inverse();
      for (int i = 0; i < 200; ++i) {
        const double u = -0.06 + 0.12 * i / 199.0;
        const double zz = (d - n.dot(S.translation() + u * S.linear().col(0))) / n.dot(S.linear().col(2));
        line.points.emplace_back(u, 0.0, zz + noise_m * gauss(rng));
      }
      plate.lines.push_back(std::move(line));
    }
    s.plates.push_back(std::move(plate));
  }
  return s;
}

std::vector<Eigen::Vector3d> nineNormals() {
  std::vector<Eigen::Vector3d> out{Eigen::Vector3d::UnitZ()};
  for (int k = 1; k < 9; ++k) {
    const double tilt = (k % 2 ? 20.0 : 32.0) * kDeg, az = k * 43.0 * kDeg;
    out.emplace_back(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az), std::cos(tilt));
  }
  return out;
}

Isometry cadGuess(const Isometry& X) { return X * pose({0.004, -0.003, 0.005}, {1.0, 0.5, -0.3}, 2.0 * kDeg); }

TEST(ProfilometerCalibration, RecoversTheMountFromAGuessMillimetresOff) {
  const Synthetic s = makeData(nineNormals(), 6, 5e-5);
  auto r = calibrateProfilometerPlanar(s.plates, cadGuess(s.X_true));
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_TRUE(r->converged);
  EXPECT_LE(r->solver_iterations, 10);
  EXPECT_LT((r->T_flange_scanner.translation() - s.X_true.translation()).norm(), 1e-4);
  EXPECT_LT(Eigen::AngleAxisd(r->T_flange_scanner.linear().transpose() * s.X_true.linear()).angle(), 0.02 * kDeg);
  // RMS falls from the guess to the noise level, every plane.
  EXPECT_GT(r->iterations.front().rms_m, 5e-4);
  EXPECT_NEAR(r->iterations.back().rms_m, 5e-5, 1e-5);
  ASSERT_EQ(r->iterations.back().plane_rms_m.size(), 9u);
  EXPECT_EQ(r->planes, 9);
  EXPECT_EQ(r->lines, 54);
  EXPECT_NE(formatConvergenceTable(*r).find("plane9"), std::string::npos);
  EXPECT_TRUE(r->warnings.empty());
}

TEST(ProfilometerCalibration, WritesTheConvergencePlot) {
  const Synthetic s = makeData(nineNormals(), 4, 1e-4);
  auto r = calibrateProfilometerPlanar(s.plates, cadGuess(s.X_true));
  ASSERT_TRUE(r.ok()) << r.error();
  const std::string path = (std::filesystem::temp_directory_path() / "leaf_probe_fig8_test.png").string();
  ASSERT_TRUE(writeConvergencePlot(*r, path).ok());
  EXPECT_GT(std::filesystem::file_size(path), 1000u);
  std::filesystem::remove(path);
}

TEST(ProfilometerCalibration, RefusesTooFewPlates) {
  const Synthetic s = makeData({Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0.3, 0, 1)}, 6, 1e-5);
  auto r = calibrateProfilometerPlanar(s.plates, s.X_true);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("at least 3 plate poses"), std::string::npos) << r.error();
}

TEST(ProfilometerCalibration, RefusesParallelPlates) {
  const Synthetic s =
      makeData({Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ()},
               6, 1e-5);
  auto r = calibrateProfilometerPlanar(s.plates, cadGuess(s.X_true));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("parallel"), std::string::npos) << r.error();
}

TEST(ProfilometerCalibration, RefusesPlatesAllTiltedAboutOneAxis) {
  std::vector<Eigen::Vector3d> normals;
  for (double tilt : {-30.0, -10.0, 10.0, 30.0}) normals.emplace_back(std::sin(tilt * kDeg), 0, std::cos(tilt * kDeg));
  const Synthetic s = makeData(normals, 6, 1e-5);
  auto r = calibrateProfilometerPlanar(s.plates, cadGuess(s.X_true));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("one axis"), std::string::npos) << r.error();
}

TEST(ProfilometerCalibration, RefusesCollinearLines) {
  const Synthetic s = makeData(nineNormals(), 6, 1e-5, true);
  auto r = calibrateProfilometerPlanar(s.plates, cadGuess(s.X_true));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("collinear"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("plate pose 0"), std::string::npos) << r.error();
}

TEST(ProfilometerCalibration, RefusesNanPosesAndEmptyLines) {
  Synthetic s = makeData(nineNormals(), 6, 1e-5);
  s.plates[2].lines[3].T_base_flange.translation().x() = std::nan("");
  auto r = calibrateProfilometerPlanar(s.plates, cadGuess(s.X_true));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("plate pose 2 line 3: the flange pose is not finite"), std::string::npos) << r.error();
  Synthetic t = makeData(nineNormals(), 6, 1e-5);
  t.plates[4].lines[1].points.resize(3);
  r = calibrateProfilometerPlanar(t.plates, cadGuess(t.X_true));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("plate pose 4 line 1 has 3 points"), std::string::npos) << r.error();
  Synthetic u = makeData(nineNormals(), 6, 1e-5);
  u.plates[1].lines.resize(1);
  r = calibrateProfilometerPlanar(u.plates, cadGuess(u.X_true));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("plate pose 1 has 1 lines"), std::string::npos) << r.error();
}

TEST(ProfilometerCalibration, WarnsWhenTheResultIsFarFromTheGuess) {
  const Synthetic s = makeData(nineNormals(), 6, 1e-5);
  const Isometry guess = s.X_true * pose({0.025, 0.0, 0.0}, {0, 0, 1}, 3.0 * kDeg);
  auto r = calibrateProfilometerPlanar(s.plates, guess);
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_FALSE(r->warnings.empty());
  EXPECT_NE(r->warnings.back().find("from the CAD guess"), std::string::npos) << r->warnings.back();
}

}  // namespace
}  // namespace leaf_probe
