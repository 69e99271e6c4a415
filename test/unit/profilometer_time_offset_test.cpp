// Profilometer time offset calibration on synthetic sweeps of known delay: plates in several poses, each crossed
// in both directions by a sweep with a trapezoidal speed profile; the lines are taken `delay` after their stamps,
// with stamp jitter, depth noise and noisy reported flange poses. The offset must be recovered within a fraction
// of a millisecond, and sweeps that do not observe it must be refused by name.
#include "leaf_probe/calibration/profilometer_time_offset.h"

#include <gtest/gtest.h>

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

/// Displacement of a trapezoidal profile (not the pipeline's: written here for the test's world).
double displacement(double t, double length, double v, double a) {
  if (t <= 0.0) return 0.0;
  double ta = v / a, la = 0.5 * a * ta * ta;
  if (2.0 * la > length) {
    ta = std::sqrt(length / a);
    la = 0.5 * length;
    v = a * ta;
  }
  const double tc = (length - 2.0 * la) / v, total = 2.0 * ta + tc;
  if (t < ta) return 0.5 * a * t * t;
  if (t < ta + tc) return la + v * (t - ta);
  if (t < total) {
    const double r = total - t;
    return length - 0.5 * a * r * r;
  }
  return length;
}

struct SweepSpec {
  Eigen::Vector3d normal;
  double cross_deg = 25.0;  ///< angle of the sweep direction out of the plate's plane
  bool both_directions = true;
};

struct World {
  Isometry X = pose({0.076, -0.003, 0.093}, {0.1, 0.2, 1.0}, -90.0 * kDeg);
  double delay_s = 0.004;
  double jitter_s = 0.0002;
  double depth_noise_m = 2e-5;
  double pose_noise_m = 1e-5;
  double speed_mps = 0.1, accel_mps2 = 0.5, length_m = 0.12;
  double line_rate_hz = 250.0, state_rate_hz = 125.0;
  unsigned seed = 7;
};

std::vector<CalibrationSweep> makeSweeps(const World& w, const std::vector<SweepSpec>& specs) {
  std::mt19937 rng(w.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<CalibrationSweep> sweeps;
  for (size_t k = 0; k < specs.size(); ++k) {
    const Eigen::Vector3d n = specs[k].normal.normalized();
    const Eigen::Vector3d centre(0.75, 0.05 * k, -0.25);
    const double plane_d = n.dot(centre);
    Eigen::Vector3d t = Eigen::Vector3d::UnitY().cross(n);
    if (t.norm() < 0.1) t = Eigen::Vector3d::UnitX().cross(n);
    t.normalize();
    const Eigen::Vector3d dir = std::cos(specs[k].cross_deg * kDeg) * t + std::sin(specs[k].cross_deg * kDeg) * n;
    // The scanner looks at the plate (z = -n), its laser line (x) across the sweep.
    Eigen::Matrix3d R;
    R.col(2) = -n;
    R.col(0) = n.cross(t).normalized();
    R.col(1) = R.col(2).cross(R.col(0));
    for (int direction : {+1, -1}) {
      if (direction < 0 && !specs[k].both_directions) continue;
      const Eigen::Vector3d d = direction * dir;
      Isometry T_scanner_start = Isometry::Identity();
      T_scanner_start.linear() = R;
      T_scanner_start.translation() = centre + 0.30 * n - 0.5 * w.length_m * d;
      const Isometry T_flange_start = T_scanner_start * w.X.inverse();
      auto flange = [&](double time) {
        Isometry T = T_flange_start;
        T.pretranslate(displacement(time, w.length_m, w.speed_mps, w.accel_mps2) * d);
        return T;
      };
      const double duration = w.length_m / w.speed_mps + w.speed_mps / w.accel_mps2;
      CalibrationSweep sweep;
      sweep.plate = static_cast<int>(k);
      for (double time = 0.0; time <= duration + 1e-9; time += 1.0 / w.state_rate_hz) {
        StampedFlangePose p{time, flange(time)};
        p.T_base_flange.translation() += w.pose_noise_m * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
        sweep.poses.push_back(p);
      }
      for (double stamp = 0.0; stamp <= duration; stamp += 1.0 / w.line_rate_hz) {
        // Taken late and jittered; stamped on time.
        const Isometry T_base_scanner = flange(stamp + w.delay_s + w.jitter_s * gauss(rng)) * w.X;
        const Eigen::Vector3d ns = T_base_scanner.linear().transpose() * n;
        const double ds = plane_d - n.dot(T_base_scanner.translation());
        TimedProfileLine line;
        line.stamp_s = stamp;
        for (int i = 0; i < 20; ++i) {
          const double x = -0.04 + 0.08 * i / 19.0;
          const double z = (ds - ns.x() * x) / ns.z() + w.depth_noise_m * gauss(rng);
          line.points.emplace_back(x, 0.0, z);
        }
        sweep.lines.push_back(std::move(line));
      }
      sweeps.push_back(std::move(sweep));
    }
  }
  return sweeps;
}

const std::vector<SweepSpec> kPlates = {{Eigen::Vector3d(0, 0, 1)},
                                        {Eigen::Vector3d(0.4, 0, 1)},
                                        {Eigen::Vector3d(0, -0.5, 1)},
                                        {Eigen::Vector3d(-0.3, 0.3, 1)}};

TEST(ProfilometerTimeOffset, RecoversAKnownStartDelay) {
  for (double delay : {0.004, -0.0113, 0.0237}) {
    World w;
    w.delay_s = delay;
    const auto sweeps = makeSweeps(w, kPlates);
    auto result = calibrateProfilometerTimeOffset(sweeps, w.X);
    ASSERT_TRUE(result) << result.error();
    EXPECT_NEAR(result->time_offset_s, delay, 1e-4) << "delay " << delay;
    EXPECT_GT(result->standard_error_s, 0.0);
    EXPECT_LT(result->standard_error_s, 5e-5);
    EXPECT_LT(result->rms_m, result->rms_zero_m);
    EXPECT_LT(result->rms_m, 1e-4);  // at the noise level (depth 0.02 mm, jitter, poses)
    EXPECT_EQ(result->sweeps, 8);
    EXPECT_EQ(result->plates, 4);
  }
}

TEST(ProfilometerTimeOffset, ToleratesAMountErrorAndOffPlatePoints) {
  World w;
  const auto clean = makeSweeps(w, kPlates);
  std::vector<CalibrationSweep> sweeps = clean;
  // Every 10th line also sees something 5 cm behind the plate.
  for (auto& s : sweeps) {
    for (size_t j = 0; j < s.lines.size(); j += 10) s.lines[j].points.emplace_back(0.0, 0.0, 0.35);
  }
  // The mount the pipeline believes is 0.5 mm and 0.1 deg off (a calibration residual).
  Isometry X = w.X;
  X.translation() += Eigen::Vector3d(0.0005, 0.0, 0.0);
  X.linear() = Eigen::AngleAxisd(0.1 * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix() * w.X.linear();
  auto result = calibrateProfilometerTimeOffset(sweeps, X);
  ASSERT_TRUE(result) << result.error();
  EXPECT_NEAR(result->time_offset_s, w.delay_s, 3e-4);
}

TEST(ProfilometerTimeOffset, RefusesSweepsThatDoNotObserveTheOffset) {
  World w;
  // Parallel to the plates and at constant speed only in the middle: a shift along the plate changes nothing.
  std::vector<SweepSpec> parallel = kPlates;
  for (auto& s : parallel) s.cross_deg = 0.0;
  auto result = calibrateProfilometerTimeOffset(makeSweeps(w, parallel), w.X);
  ASSERT_FALSE(result) << result->time_offset_s << " se " << result->standard_error_s << " rms " << result->rms_m;
  EXPECT_NE(result.error().find("not observed"), std::string::npos) << result.error();
}

TEST(ProfilometerTimeOffset, NamesBadInput) {
  World w;
  auto none = calibrateProfilometerTimeOffset({}, w.X);
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().find("no sweeps"), std::string::npos);
  auto sweeps = makeSweeps(w, {kPlates[0]});
  sweeps[1].poses.resize(1);
  auto few = calibrateProfilometerTimeOffset(sweeps, w.X);
  ASSERT_FALSE(few);
  EXPECT_NE(few.error().find("sweep 1: needs at least 2"), std::string::npos) << few.error();
  auto sparse = makeSweeps(w, {kPlates[0]});
  for (auto& s : sparse) s.lines.resize(5);
  auto little = calibrateProfilometerTimeOffset(sparse, w.X);
  ASSERT_FALSE(little);
  EXPECT_NE(little.error().find("points in all sweeps"), std::string::npos) << little.error();
}

TEST(ProfilometerTimeOffset, InterpolatesPoses) {
  std::vector<StampedFlangePose> poses = {{0.0, pose({0, 0, 0}, {0, 0, 1}, 0.0)},
                                          {1.0, pose({1, 0, 0}, {0, 0, 1}, 90.0 * kDeg)}};
  Isometry T;
  ASSERT_TRUE(interpolateFlangePose(poses, 0.5, &T));
  EXPECT_NEAR(T.translation().x(), 0.5, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(T.linear()).angle(), 45.0 * kDeg, 1e-9);
  EXPECT_FALSE(interpolateFlangePose(poses, 1.01, &T));
  EXPECT_FALSE(interpolateFlangePose(poses, -0.01, &T));
}

}  // namespace
}  // namespace leaf_probe
