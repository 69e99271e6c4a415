// Kinect hand-eye: Park-Martin through cv::calibrateHandEye on synthetic poses with a known mount, degenerate pose
// sets warned about or refused, and the chessboard found in the simulated IR image at its true pose.
#include "leaf_probe/calibration/handeye_calibration.h"

#include <gtest/gtest.h>

#include <random>

#include "leaf_probe/sim/simulated_chamber.h"

namespace leaf_probe {
namespace {

constexpr double kDeg = M_PI / 180.0;

Isometry pose(const Eigen::Vector3d& t, const Eigen::Vector3d& axis, double angle) {
  Isometry T = Isometry::Identity();
  T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

const Isometry kMount = pose({-0.087, 0.004, 0.072}, {0.2, 1.0, 0.1}, 1.2 * kDeg);
const Isometry kTarget = pose({0.9, -0.1, -0.4}, {0.0, 1.0, 0.0}, -25.0 * kDeg);

std::vector<HandEyeSample> samples(int n, double max_angle_deg, bool one_axis, unsigned seed = 3) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::vector<HandEyeSample> out;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d axis = one_axis ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d(uni(rng), uni(rng), uni(rng));
    // The flange looking down, turned about `axis` by up to max_angle_deg.
    Isometry T_base_flange =
        pose({0.5 + 0.1 * uni(rng), 0.1 * uni(rng), 0.5 + 0.1 * uni(rng)}, axis, max_angle_deg * kDeg * uni(rng));
    T_base_flange.linear() =
        Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix() * T_base_flange.linear();
    HandEyeSample s;
    s.T_base_flange = T_base_flange;
    s.T_camera_target = (T_base_flange * kMount).inverse() * kTarget;
    out.push_back(s);
  }
  return out;
}

TEST(HandEyeCalibration, ParkRecoversTheMount) {
  auto r = calibrateHandEyePark(samples(10, 30.0, false));
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_LT((r->T_flange_camera.translation() - kMount.translation()).norm(), 1e-6);
  EXPECT_LT(Eigen::AngleAxisd(r->T_flange_camera.linear().transpose() * kMount.linear()).angle(), 1e-6);
  EXPECT_LT(r->residual_mm, 1e-3);
  EXPECT_TRUE(r->warnings.empty());
}

TEST(HandEyeCalibration, TooFewPosesIsAnError) {
  auto r = calibrateHandEyePark(samples(2, 30.0, false));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("at least 3 poses"), std::string::npos) << r.error();
}

TEST(HandEyeCalibration, DegeneratePoseSetsAreWarnedAbout) {
  auto small = calibrateHandEyePark(samples(10, 4.0, false));
  ASSERT_TRUE(small.ok()) << small.error();
  ASSERT_FALSE(small->warnings.empty());
  EXPECT_NE(small->warnings.front().find("largest rotation"), std::string::npos) << small->warnings.front();
  auto planar = calibrateHandEyePark(samples(10, 40.0, true));
  if (planar.ok()) {
    bool axis_warning = false;
    for (const auto& w : planar->warnings) axis_warning |= w.find("about one axis") != std::string::npos;
    EXPECT_TRUE(axis_warning);
  }
  auto few = calibrateHandEyePark(samples(4, 30.0, false));
  ASSERT_TRUE(few.ok()) << few.error();
  ASSERT_FALSE(few->warnings.empty());
  EXPECT_NE(few->warnings.front().find("only 4 poses"), std::string::npos);
}

TEST(HandEyeCalibration, NanPoseIsAnError) {
  auto s = samples(6, 30.0, false);
  s[4].T_base_flange.translation().y() = std::nan("");
  auto r = calibrateHandEyePark(s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("sample 4"), std::string::npos) << r.error();
}

TEST(ChessboardDetection, FindsTheBoardInTheSimulatedIrImageAtItsTruePose) {
  ChessboardTarget target;
  target.inner_cols = 7;
  target.inner_rows = 4;
  target.square_m = 0.05;
  target.T_base_target = pose({0.9, -0.15, -0.3}, {0.3, 1.0, 0.0}, -20.0 * kDeg);
  Scene scene;
  scene.labels.push_back({});
  std::vector<Eigen::Vector3f> grid;
  for (double y : {-0.1, 0.25}) {
    for (double x : {-0.1, 0.4}) grid.push_back((target.T_base_target * Eigen::Vector3d(x, y, 0)).cast<float>());
  }
  scene.mesh.addGrid(grid, 2, 2, 0);
  WorldConfig world;  // default error sources; the IR image depends only on the true camera pose
  SensingUnitFrames belief;
  belief.T_flange_kinect = world.T_flange_kinect;
  JointLimits limits;
  const UrKinematics kinematics;
  // A flange pose that puts the camera 0.8 m above the board, looking at it.
  const Eigen::Vector3d centre = target.T_base_target * Eigen::Vector3d(0.15, 0.075, 0.0);
  const Eigen::Vector3d z = -target.T_base_target.linear().col(2);
  Isometry T_base_camera = Isometry::Identity();
  T_base_camera.linear() << target.T_base_target.linear().col(0), -target.T_base_target.linear().col(1), z;
  T_base_camera.translation() = centre - 0.8 * z;
  auto q = kinematics.inverse(T_base_camera * world.T_flange_kinect.inverse(), limits);
  ASSERT_TRUE(q.ok() && !q->empty());
  auto chamber = SimulatedChamber::create(scene, belief, world, KinectConfig(), ProfilometerConfig(),
                                          q->front() + world.encoder_offset_rad, limits);
  ASSERT_TRUE(chamber.ok()) << chamber.error();
  (*chamber)->setTarget(target);
  auto image = (*chamber)->captureIntensity();
  ASSERT_TRUE(image.ok()) << image.error();
  ChessboardSpec spec{target.inner_cols, target.inner_rows, target.square_m};
  auto det = detectChessboard(*image, spec, (*chamber)->kinectIntrinsics());
  ASSERT_TRUE(det.ok()) << det.error();
  const Isometry truth = ((*chamber)->trueFlange() * world.T_flange_kinect).inverse() * target.T_base_target;
  EXPECT_LT((det->T_camera_target.translation() - truth.translation()).norm(), 0.002);
  EXPECT_LT(Eigen::AngleAxisd(det->T_camera_target.linear().transpose() * truth.linear()).angle(), 0.3 * kDeg);
  EXPECT_LT(det->reprojection_rms_px, 0.3);

  (*chamber)->setTarget(std::nullopt);
  auto blank = (*chamber)->captureIntensity();
  ASSERT_TRUE(blank.ok());
  auto none = detectChessboard(*blank, spec, (*chamber)->kinectIntrinsics());
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().find("no chessboard"), std::string::npos);
}

}  // namespace
}  // namespace leaf_probe
