#include "leaf_probe/robot/urdf_frames.h"
#include "leaf_probe/common/package_paths.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace leaf_probe {
namespace {

std::string shippedUrdf() {
  std::ifstream in(packageDir() + "/config/urdf/ur10_leaf_probe.urdf");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(UrdfFrames, SensingUnitCarriesThePapersCalibration) {
  auto frames = sensingUnitFromUrdf(shippedUrdf());
  ASSERT_TRUE(frames.ok()) << frames.error();
  EXPECT_LT((frames->tip_in_flange_m - Eigen::Vector3d(0.0866, 0.0268, 0.2485)).norm(), 1e-12);
  // Paper's hand-to-scanner: rotation rows (0 1 0), (-1 0 0), (0 0 1), translation (0.076, 0, 0.094).
  Eigen::Matrix3d R;
  R << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  EXPECT_LT((frames->T_flange_profilometer.linear() - R).norm(), 1e-9);
  EXPECT_LT((frames->T_flange_profilometer.translation() - Eigen::Vector3d(0.076, 0, 0.094)).norm(), 1e-12);
  // The Kinect looks along the flange z axis.
  EXPECT_NEAR(frames->T_flange_kinect.linear().col(2).dot(Eigen::Vector3d::UnitZ()), 1.0, 1e-12);
}

TEST(UrdfFrames, RefusesMovingJointsAndUnknownLinks) {
  const std::string urdf = shippedUrdf();
  auto through_arm = fixedTransformFromUrdf(urdf, "base_link", "tool0");
  ASSERT_FALSE(through_arm.ok());
  EXPECT_NE(through_arm.error().find("moving joint"), std::string::npos) << through_arm.error();
  auto unknown = fixedTransformFromUrdf(urdf, "flange", "no_such_link");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("no_such_link"), std::string::npos);
  EXPECT_FALSE(fixedTransformFromUrdf("<robot", "a", "b").ok());
}

}  // namespace
}  // namespace leaf_probe
