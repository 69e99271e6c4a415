#include "leaf_probe/sim/profilometer_model.h"
#include "leaf_probe/common/package_paths.h"

#include <yaml-cpp/yaml.h>

#include <gtest/gtest.h>

#include <cmath>

#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {
namespace {

// Plane facing the sensor at sensor-frame z = depth (sensor at the origin, looking along +z).
TriangleMesh plane(double depth_m) {
  TriangleMesh mesh;
  mesh.addBox({-1, -1, depth_m}, {1, 1, depth_m + 0.01}, 0);
  return mesh;
}

double lineWidth(const ProfileLine& line) {
  float lo = 1e9f, hi = -1e9f;
  for (const auto& p : line.points) {
    if (!std::isfinite(p.x())) continue;
    lo = std::min(lo, p.x());
    hi = std::max(hi, p.x());
  }
  return hi - lo;
}

TEST(ProfilometerModelTest, FanGeometryMatchesTheDatasheet) {
  for (const double depth : {0.156, 0.3, 0.444}) {
    auto caster = RayCaster::create(plane(depth));
    ASSERT_TRUE(caster.ok());
    ProfilometerModel model(ProfilometerConfig{}, **caster);
    const ProfileLine line = model.scan(Isometry::Identity());
    ASSERT_EQ(line.points.size(), 800u);
    EXPECT_EQ(line.valid_count, 800) << depth;
    const double expected_width = 0.110 + (depth - 0.155) * (0.240 - 0.110) / (0.445 - 0.155);
    EXPECT_NEAR(lineWidth(line), expected_width, 1e-4) << depth;
    double mean = 0.0, max_dev = 0.0;
    for (const auto& p : line.points) {
      mean += p.z() / 800.0;
      EXPECT_NEAR(p.y(), 0.0f, 1e-7f);
    }
    for (const auto& p : line.points) max_dev = std::max(max_dev, std::abs(p.z() - depth));
    EXPECT_NEAR(mean, depth, 2e-6);
    EXPECT_LT(max_dev, 5e-5);  // 5 um noise, < 10 sigma
    EXPECT_GT(max_dev, 1e-6);  // but noisy
  }
}

TEST(ProfilometerModelTest, OutOfRangeIsInfinity) {
  for (const double depth : {0.10, 0.50}) {
    auto caster = RayCaster::create(plane(depth));
    ProfilometerModel model(ProfilometerConfig{}, **caster);
    const ProfileLine line = model.scan(Isometry::Identity());
    EXPECT_EQ(line.valid_count, 0) << depth;
    for (const auto& p : line.points) EXPECT_TRUE(std::isinf(p.z()) && p.z() > 0);
  }
}

TEST(ProfilometerModelTest, CameraShadowInvalidatesPoints) {
  // A fin between the laser plane (y = 0) and the camera (y = +0.06): the laser reaches the plane at z = 0.4,
  // but the camera's line of sight crosses the fin.
  TriangleMesh mesh = plane(0.4);
  mesh.addBox({-0.02, 0.02, 0.25}, {0.02, 0.025, 0.35}, 1);
  auto caster = RayCaster::create(mesh);
  ProfilometerModel model(ProfilometerConfig{}, **caster);
  const ProfileLine line = model.scan(Isometry::Identity());
  int shadowed_inside = 0, valid_outside = 0, inside = 0, outside = 0;
  const double apex = model.fanApexZ();
  for (int i = 0; i < 800; ++i) {
    const double half = std::atan(0.5 * (0.240 - 0.110) / (0.445 - 0.155));
    const double theta = -half + 2 * half * i / 799.0;
    const double x_at_fin = (0.3 - apex) * std::tan(theta);
    const double x_on_plane = (0.4 - apex) * std::tan(theta);
    if (std::abs(x_at_fin) < 0.015 && std::abs(x_on_plane) < 0.015) {
      ++inside;
      shadowed_inside += std::isinf(line.points[i].z());
    } else if (std::abs(x_on_plane) > 0.05) {
      ++outside;
      valid_outside += std::isfinite(line.points[i].z());
    }
  }
  EXPECT_GT(inside, 20);
  EXPECT_EQ(shadowed_inside, inside);
  EXPECT_EQ(valid_outside, outside);
  // With no baseline the camera sits on the laser plane and sees every lit point.
  ProfilometerConfig no_baseline;
  no_baseline.camera_baseline_m = 0.0;
  ProfilometerModel coaxial(no_baseline, **caster);
  EXPECT_EQ(coaxial.scan(Isometry::Identity()).valid_count, 800);
}

TEST(ProfilometerModelTest, LaserOcclusionShowsTheNearerSurface) {
  TriangleMesh mesh = plane(0.4);
  mesh.addBox({-0.01, -0.01, 0.3}, {0.01, 0.01, 0.31}, 7);
  auto caster = RayCaster::create(mesh);
  ProfilometerConfig config;
  config.camera_baseline_m = 0.0;
  ProfilometerModel model(config, **caster);
  const ProfileLine line = model.scan(Isometry::Identity());
  const Eigen::Vector3f centre = line.points[400];
  EXPECT_NEAR(centre.z(), 0.3f, 1e-4f);
  EXPECT_EQ(line.labels[400], 7);
}

TEST(ProfilometerModelTest, FollowsTheSensorPose) {
  auto caster = RayCaster::create(plane(0.0));  // plane z in [0, 0.01], top face at z = 0.01
  ProfilometerModel model(ProfilometerConfig{}, **caster);
  Isometry T_base_sensor = Isometry::Identity();
  T_base_sensor.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();  // looking down
  T_base_sensor.translation() = Eigen::Vector3d(0.1, 0.2, 0.31);
  const ProfileLine line = model.scan(T_base_sensor);
  EXPECT_EQ(line.valid_count, 800);
  EXPECT_NEAR(line.points[400].z(), 0.30f, 1e-4f);
}

TEST(ProfilometerModelTest, StampsCarryDelayAndJitter) {
  auto caster = RayCaster::create(plane(0.3));
  ProfilometerConfig config;
  config.start_delay_s = 0.02;
  config.jitter_sigma_s = 0.001;
  ProfilometerModel model(config, **caster);
  double sum = 0.0, sum2 = 0.0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const double e = model.reportedStamp(10.0) - 10.0;
    sum += e;
    sum2 += e * e;
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, 0.02, 2e-4);
  EXPECT_NEAR(std::sqrt(sum2 / n - mean * mean), 0.001, 1e-4);
  EXPECT_DOUBLE_EQ(model.linePeriodS(), 1.0 / 2000.0);
}

}  // namespace
}  // namespace leaf_probe

namespace leaf_probe {
namespace {

TEST(ProfilometerModelConfigTest, ShippedConfigLoadsWithTheDatasheetValues) {
  const std::string file = packageDir() + "/config/sim.yaml";
  auto root = loadYamlFile(file);
  ASSERT_TRUE(root.ok()) << root.error();
  auto config = loadProfilometerConfig((*root)["profilometer"], file);
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->points_per_line, 800);
  EXPECT_DOUBLE_EQ(config->min_range_m, 0.155);
  EXPECT_DOUBLE_EQ(config->max_range_m, 0.445);
  EXPECT_DOUBLE_EQ(config->width_near_m, 0.110);
  EXPECT_DOUBLE_EQ(config->width_far_m, 0.240);
  EXPECT_DOUBLE_EQ(config->scan_rate_hz, 2000.0);
}

TEST(ProfilometerModelConfigTest, BadValuesAreErrors) {
  EXPECT_FALSE(loadProfilometerConfig(YAML::Load("{width_near_m: 0.3, width_far_m: 0.2}"), "p.yaml").ok());
  EXPECT_FALSE(loadProfilometerConfig(YAML::Load("{points_per_line: 1}"), "p.yaml").ok());
  auto unknown = loadProfilometerConfig(YAML::Load("{laser_colour: blue}"), "p.yaml");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("profilometer.laser_colour"), std::string::npos) << unknown.error();
}

}  // namespace
}  // namespace leaf_probe
