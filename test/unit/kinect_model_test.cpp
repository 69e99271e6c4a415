#include "leaf_probe/sim/kinect_model.h"
#include "leaf_probe/common/package_paths.h"

#include <yaml-cpp/yaml.h>

#include <gtest/gtest.h>

#include <cmath>

#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {
namespace {

// A wall facing the camera at z = depth (camera at the origin looking along +z), plus an optional box in front.
std::unique_ptr<RayCaster> wallScene(double depth_m, bool with_box) {
  TriangleMesh mesh;
  mesh.addBox({-20, -20, depth_m}, {20, 20, depth_m + 0.1}, 0);
  if (with_box) mesh.addBox({-0.2, -0.2, depth_m - 0.5}, {0.2, 0.2, depth_m - 0.4}, 1);
  auto caster = RayCaster::create(mesh);
  return std::move(caster.value());
}

struct Stats {
  int valid = 0;
  double mean_m = 0.0;
  double stddev_m = 0.0;
};

Stats depthStats(const cv::Mat& depth_mm) {
  Stats s;
  double sum = 0.0, sum2 = 0.0;
  for (int v = 0; v < depth_mm.rows; ++v) {
    for (int u = 0; u < depth_mm.cols; ++u) {
      const uint16_t d = depth_mm.at<uint16_t>(v, u);
      if (d == 0) continue;
      ++s.valid;
      sum += d * 1e-3;
      sum2 += d * 1e-3 * d * 1e-3;
    }
  }
  if (s.valid) {
    s.mean_m = sum / s.valid;
    s.stddev_m = std::sqrt(std::max(0.0, sum2 / s.valid - s.mean_m * s.mean_m));
  }
  return s;
}

TEST(KinectModelTest, IntrinsicsMatchTheFieldOfView) {
  auto caster = wallScene(1.0, false);
  KinectModel kinect(KinectConfig{}, *caster);
  const PinholeIntrinsics k = kinect.intrinsics();
  EXPECT_EQ(k.width_px, 512);
  EXPECT_EQ(k.height_px, 424);
  EXPECT_NEAR(2.0 * std::atan(0.5 * k.width_px / k.fx) * 180.0 / M_PI, 70.0, 1e-9);
  EXPECT_NEAR(2.0 * std::atan(0.5 * k.height_px / k.fy) * 180.0 / M_PI, 60.0, 1e-9);
  EXPECT_NEAR(k.cx, 255.5, 1e-12);
}

TEST(KinectModelTest, FlatWallGivesItsDepthInMillimetres) {
  auto caster = wallScene(1.2, false);
  KinectModel kinect(KinectConfig{}, *caster);
  const DepthFrame frame = kinect.render(Isometry::Identity());
  ASSERT_EQ(frame.depth_mm.type(), CV_16UC1);
  ASSERT_EQ(frame.depth_mm.cols, 512);
  ASSERT_EQ(frame.depth_mm.rows, 424);
  const Stats s = depthStats(frame.depth_mm);
  EXPECT_EQ(s.valid, 512 * 424);  // z, not ray length: every pixel sees the same plane depth
  EXPECT_NEAR(s.mean_m, 1.2, 0.001);
  EXPECT_LT(s.stddev_m, 0.005);
}

TEST(KinectModelTest, NoiseGrowsWithRangeAndRangeLimitsHold) {
  KinectConfig config;
  config.width_px = 64;
  config.height_px = 53;
  auto near_caster = wallScene(0.8, false);
  auto far_caster = wallScene(4.3, false);
  auto beyond_caster = wallScene(5.0, false);
  auto too_close = wallScene(0.3, false);
  KinectModel near_kinect(config, *near_caster), far_kinect(config, *far_caster);
  KinectModel beyond(config, *beyond_caster), close(config, *too_close);
  const Stats n = depthStats(near_kinect.render(Isometry::Identity()).depth_mm);
  const Stats f = depthStats(far_kinect.render(Isometry::Identity()).depth_mm);
  EXPECT_GT(f.stddev_m, 3.0 * n.stddev_m);
  EXPECT_GT(f.stddev_m, 0.005);
  EXPECT_LT(f.stddev_m, 0.015);
  EXPECT_EQ(depthStats(beyond.render(Isometry::Identity()).depth_mm).valid, 0);
  EXPECT_EQ(depthStats(close.render(Isometry::Identity()).depth_mm).valid, 0);
}

TEST(KinectModelTest, FlyingPixelsAppearOnlyAtDepthEdges) {
  KinectConfig config;
  config.noise_sigma_near_m = 0.0;
  config.noise_sigma_far_m = 0.0;
  config.flying_pixel_probability = 1.0;
  auto caster = wallScene(2.0, true);  // box front face at 1.5 m in front of the 2.0 m wall
  KinectModel kinect(config, *caster);
  cv::Mat truth;
  kinect.renderTrue(Isometry::Identity(), truth);
  const DepthFrame frame = kinect.render(Isometry::Identity());
  int mixed = 0, mixed_off_edge = 0;
  for (int v = 1; v + 1 < frame.depth_mm.rows; ++v) {
    for (int u = 1; u + 1 < frame.depth_mm.cols; ++u) {
      const double d = frame.depth_mm.at<uint16_t>(v, u) * 1e-3;
      const bool is_mixed = std::abs(d - 1.5) > 0.002 && std::abs(d - 2.0) > 0.002;
      if (!is_mixed) continue;
      ++mixed;
      EXPECT_GT(d, 1.5 - 0.002);
      EXPECT_LT(d, 2.0 + 0.002);
      bool edge = false;
      for (int k = -1; k <= 1; ++k) {
        edge = edge || std::abs(truth.at<float>(v + k, u) - truth.at<float>(v, u)) > 0.3 ||
               std::abs(truth.at<float>(v, u + k) - truth.at<float>(v, u)) > 0.3;
      }
      mixed_off_edge += !edge;
    }
  }
  EXPECT_GT(mixed, 50);  // the box outline in pixels (a 0.4 m square at 1.5 m spans ~100 px a side)
  EXPECT_EQ(mixed_off_edge, 0);
}

TEST(KinectModelTest, ProjectionIsConsistentWithIntrinsics) {
  KinectConfig config;
  config.noise_sigma_near_m = 0.0;
  config.noise_sigma_far_m = 0.0;
  config.flying_pixel_probability = 0.0;
  auto caster = wallScene(2.0, true);
  KinectModel kinect(config, *caster);
  const PinholeIntrinsics k = kinect.intrinsics();
  cv::Mat truth;
  const DepthFrame frame = kinect.renderTrue(Isometry::Identity(), truth);
  // The box face spans x in [-0.2, 0.2] at z = 1.5: project its right edge, check labels on either side.
  const double u_edge = k.cx + k.fx * 0.2 / 1.5;
  const int v = static_cast<int>(k.cy);
  EXPECT_EQ(frame.labels.at<int>(v, static_cast<int>(std::floor(u_edge)) - 1), 1);
  EXPECT_EQ(frame.labels.at<int>(v, static_cast<int>(std::ceil(u_edge)) + 1), 0);
  // Turned around (looking along base -z) the camera sees nothing: the rays follow T_base_camera.
  Isometry T = Isometry::Identity();
  T.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  cv::Mat rotated;
  kinect.renderTrue(T, rotated);
  EXPECT_EQ(cv::countNonZero(rotated), 0);
}

TEST(KinectModelTest, NonFinitePoseGivesAnEmptyImage) {
  auto caster = wallScene(1.0, false);
  KinectModel kinect(KinectConfig{}, *caster);
  Isometry T = Isometry::Identity();
  T.translation().x() = std::nan("");
  EXPECT_EQ(cv::countNonZero(kinect.render(T).depth_mm), 0);
}

}  // namespace
}  // namespace leaf_probe

namespace leaf_probe {
namespace {

TEST(KinectModelConfigTest, ShippedConfigLoadsWithTheDatasheetValues) {
  const std::string file = packageDir() + "/config/sim.yaml";
  auto root = loadYamlFile(file);
  ASSERT_TRUE(root.ok()) << root.error();
  auto config = loadKinectConfig((*root)["kinect"], file);
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->width_px, 512);
  EXPECT_EQ(config->height_px, 424);
  EXPECT_DOUBLE_EQ(config->horizontal_fov_deg, 70.0);
  EXPECT_DOUBLE_EQ(config->vertical_fov_deg, 60.0);
  EXPECT_DOUBLE_EQ(config->min_range_m, 0.5);
  EXPECT_DOUBLE_EQ(config->max_range_m, 4.5);
}

TEST(KinectModelConfigTest, BadValuesAreErrorsNamingTheKey) {
  auto unknown = loadKinectConfig(YAML::Load("{width_px: 512, colour: true}"), "k.yaml");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("kinect.colour"), std::string::npos) << unknown.error();
  auto range = loadKinectConfig(YAML::Load("{min_range_m: 3.0, max_range_m: 2.0}"), "k.yaml");
  ASSERT_FALSE(range.ok());
  EXPECT_NE(range.error().find("max_range_m"), std::string::npos) << range.error();
  EXPECT_FALSE(loadKinectConfig(YAML::Load("{horizontal_fov_deg: 200}"), "k.yaml").ok());
}

}  // namespace
}  // namespace leaf_probe
