// Calibration files and session folders: round trips, strict loading, and clear errors for missing files, missing
// keys and NaN poses.
#include "leaf_probe/calibration/calibration_session.h"

#include "leaf_probe/common/package_paths.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;

class CalibrationFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() / ("leaf_probe_calibration_files_" +
                                         std::string(::testing::UnitTest::GetInstance()->current_test_info()->name())))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const std::string& name, const std::string& text) { std::ofstream(dir_ + "/" + name) << text; }
  std::string dir_;
};

Isometry somePose() {
  Isometry T = Isometry::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.07, -0.002, 0.09);
  return T;
}

TEST_F(CalibrationFilesTest, MountFilesRoundTripAndOverrideTheCadFrames) {
  TcpCalibrationFile tcp;
  tcp.tip_in_flange_m = Eigen::Vector3d(0.088, 0.025, 0.251);
  tcp.poses = 8;
  ASSERT_TRUE(writeTcpCalibration(tcp, dir_ + "/tcp.yaml").ok());
  MountCalibrationFile kinect;
  kinect.child = "kinect2_ir_optical_frame";
  kinect.T_parent_child = somePose();
  ASSERT_TRUE(writeMountCalibration(kinect, "kinect_handeye", dir_ + "/kinect_handeye.yaml").ok());
  MountCalibrationFile prof;
  prof.child = "profilometer_optical_frame";
  prof.T_parent_child = somePose().inverse();
  prof.iterations = 4;
  ASSERT_TRUE(writeMountCalibration(prof, "profilometer", dir_ + "/profilometer.yaml").ok());
  // Without a time offset the file has none, and the job uses 0; with one it comes back.
  auto no_offset = profilometerTimeOffset(dir_);
  ASSERT_TRUE(no_offset.ok()) << no_offset.error();
  EXPECT_EQ(*no_offset, 0.0);
  prof.time_offset_s = 0.0041234;
  prof.time_offset_se_s = 2e-6;
  prof.sweeps = 8;
  ASSERT_TRUE(writeMountCalibration(prof, "profilometer", dir_ + "/profilometer.yaml").ok());
  auto offset = profilometerTimeOffset(dir_);
  ASSERT_TRUE(offset.ok()) << offset.error();
  EXPECT_NEAR(*offset, 0.0041234, 1e-9);
  auto prof_back = loadMountCalibration(dir_ + "/profilometer.yaml", "profilometer");
  ASSERT_TRUE(prof_back.ok()) << prof_back.error();
  EXPECT_EQ(prof_back->sweeps, 8);

  SensingUnitFrames cad;
  std::vector<std::string> used, warnings;
  auto frames = applyCalibration(cad, dir_, &used, &warnings);
  ASSERT_TRUE(frames.ok()) << frames.error();
  EXPECT_EQ(used.size(), 3u);
  EXPECT_LT((frames->tip_in_flange_m - tcp.tip_in_flange_m).norm(), 1e-9);
  EXPECT_LT((frames->T_flange_kinect.matrix() - kinect.T_parent_child.matrix()).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((frames->T_flange_profilometer.matrix() - prof.T_parent_child.matrix()).cwiseAbs().maxCoeff(), 1e-8);
  // Identity CAD frames are far from these results: warnings with the numbers.
  ASSERT_FALSE(warnings.empty());
  EXPECT_NE(warnings.front().find("mm and"), std::string::npos) << warnings.front();
}

TEST(CalibratedUrdf, CarriesTheCalibrationIntoTheSensorJoints) {
  std::ifstream in(packageDir() + "/config/urdf/ur10_leaf_probe.urdf");
  std::stringstream urdf;
  urdf << in.rdbuf();
  auto cad = sensingUnitFromUrdf(urdf.str());
  ASSERT_TRUE(cad.ok()) << cad.error();
  SensingUnitFrames calibrated = *cad;
  calibrated.T_flange_kinect = somePose();
  calibrated.T_flange_profilometer = somePose().inverse();
  calibrated.tip_in_flange_m += Eigen::Vector3d(0.002, -0.001, 0.003);
  auto text = urdfWithCalibration(urdf.str(), calibrated);
  ASSERT_TRUE(text.ok()) << text.error();
  auto back = sensingUnitFromUrdf(*text);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_LT((back->T_flange_kinect.matrix() - calibrated.T_flange_kinect.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((back->tip_in_flange_m - calibrated.tip_in_flange_m).norm(), 1e-9);
  EXPECT_FALSE(urdfWithCalibration("<robot name=\"x\"/>", calibrated).ok());
}

TEST_F(CalibrationFilesTest, MissingFilesAndKeysAreNamed) {
  auto frames = applyCalibration(SensingUnitFrames(), dir_);
  ASSERT_FALSE(frames.ok());
  EXPECT_NE(frames.error().find("tcp.yaml"), std::string::npos) << frames.error();
  write("kinect_handeye.yaml", "kinect_handeye:\n  child: kinect2_ir_optical_frame\n  xyz_m: [0, 0, 0]\n");
  auto k = loadMountCalibration(dir_ + "/kinect_handeye.yaml", "kinect_handeye");
  ASSERT_FALSE(k.ok());
  EXPECT_NE(k.error().find("quaternion_xyzw"), std::string::npos) << k.error();
  write("profilometer.yaml",
        "profilometer:\n  child: profilometer_optical_frame\n  xyz_m: [0, 0, 0]\n  quaternion_xyzw: [0, 0, 0, 1]\n"
        "  typo: 1\n");
  auto p = loadMountCalibration(dir_ + "/profilometer.yaml", "profilometer");
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.error().find("typo"), std::string::npos) << p.error();
}

TEST_F(CalibrationFilesTest, SessionsRoundTripAndNameWhatIsMissing) {
  ASSERT_TRUE(writeTcpSession(dir_ + "/tcp", {somePose(), somePose().inverse()}).ok());
  auto poses = readTcpSession(dir_ + "/tcp");
  ASSERT_TRUE(poses.ok()) << poses.error();
  ASSERT_EQ(poses->size(), 2u);
  EXPECT_LT(((*poses)[1].matrix() - somePose().inverse().matrix()).cwiseAbs().maxCoeff(), 1e-8);

  auto missing = readTcpSession(dir_ + "/nothing_here");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("does not exist"), std::string::npos);
  fs::create_directories(dir_ + "/empty");
  auto empty = solveProfilometerSession(dir_ + "/empty");
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.error().find("missing profilometer_samples.yaml"), std::string::npos) << empty.error();

  ProfilometerSession s;
  s.initial_T_flange_scanner = somePose();
  s.plates.resize(2);
  s.plates[1].lines.push_back({somePose(), {Eigen::Vector3d(0.01, 0, 0.3), Eigen::Vector3d(0.02, 0, 0.31)}});
  ASSERT_TRUE(writeProfilometerSession(dir_ + "/prof", s).ok());
  auto back = readProfilometerSession(dir_ + "/prof");
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->plates.size(), 2u);
  ASSERT_EQ(back->plates[1].lines.size(), 1u);
  EXPECT_NEAR(back->plates[1].lines[0].points[1].z(), 0.31, 1e-9);
  EXPECT_TRUE(back->sweeps.empty());

  // Sweeps for the time offset: lines grouped by stamp, poses sorted by stamp.
  CalibrationSweep sweep;
  sweep.plate = 1;
  // Stamps of a robot's clock (1.8e9 s): kept to the microsecond.
  sweep.lines = {{1797364768.250000, {Eigen::Vector3d(0.01, 0, 0.3), Eigen::Vector3d(0.02, 0, 0.29)}},
                 {1797364768.250500, {Eigen::Vector3d(0.0, 0, 0.31)}}};
  sweep.poses = {{1797364768.2, somePose()}, {1797364768.3, somePose().inverse()}};
  s.sweeps = {sweep, sweep};
  ASSERT_TRUE(writeProfilometerSession(dir_ + "/prof", s).ok());
  auto with_sweeps = readProfilometerSession(dir_ + "/prof");
  ASSERT_TRUE(with_sweeps.ok()) << with_sweeps.error();
  ASSERT_EQ(with_sweeps->sweeps.size(), 2u);
  ASSERT_EQ(with_sweeps->sweeps[1].lines.size(), 2u);
  EXPECT_EQ(with_sweeps->sweeps[1].lines[0].points.size(), 2u);
  EXPECT_NEAR(with_sweeps->sweeps[1].lines[1].stamp_s, 1797364768.2505, 2e-6);
  ASSERT_EQ(with_sweeps->sweeps[1].poses.size(), 2u);
  EXPECT_LT(
      (with_sweeps->sweeps[1].poses[1].T_base_flange.matrix() - somePose().inverse().matrix()).cwiseAbs().maxCoeff(),
      1e-9);
  std::ofstream(dir_ + "/prof/" + kProfilometerSweepPosesFile)
      << "sweep,stamp_s,x_m,y_m,z_m,qx,qy,qz,qw\n7,0.1,0,0,0,0,0,0,1\n";
  auto bad_sweep = readProfilometerSession(dir_ + "/prof");
  ASSERT_FALSE(bad_sweep.ok());
  EXPECT_NE(bad_sweep.error().find(std::string(kProfilometerSweepPosesFile) + ":2: malformed row"), std::string::npos)
      << bad_sweep.error();
  s.sweeps.clear();
  ASSERT_TRUE(writeProfilometerSession(dir_ + "/prof", s).ok());
  fs::remove(dir_ + "/prof/" + kProfilometerPointsFile);
  auto no_points = readProfilometerSession(dir_ + "/prof");
  ASSERT_FALSE(no_points.ok());
  EXPECT_NE(no_points.error().find(kProfilometerPointsFile), std::string::npos);
}

TEST_F(CalibrationFilesTest, NanPosesInASessionAreNamed) {
  fs::create_directories(dir_ + "/tcp");
  write("tcp/tcp_poses.yaml",
        "tcp_session:\n  poses:\n    - {xyz_m: [0, 0, 0], quaternion_xyzw: [0, 0, 0, 1]}\n"
        "    - {xyz_m: [.nan, 0, 0], quaternion_xyzw: [0, 0, 0, 1]}\n");
  auto poses = readTcpSession(dir_ + "/tcp");
  ASSERT_FALSE(poses.ok());
  EXPECT_NE(poses.error().find("poses[1]"), std::string::npos) << poses.error();
  EXPECT_NE(poses.error().find("xyz_m: expected finite numbers"), std::string::npos) << poses.error();
}

TEST_F(CalibrationFilesTest, AHandEyeSessionWithoutTheTargetInAnyImageSaysSo) {
  HandEyeSession s;
  s.intrinsics = {64, 48, 50.0, 50.0, 31.5, 23.5};
  s.images = {"a.png"};
  s.T_base_flange = {somePose()};
  ASSERT_TRUE(writeHandEyeSession(dir_ + "/he", s).ok());
  auto missing_image = solveHandEyeSession(dir_ + "/he");
  ASSERT_FALSE(missing_image.ok());
  EXPECT_NE(missing_image.error().find("a.png, which is missing"), std::string::npos) << missing_image.error();
  cv::imwrite(dir_ + "/he/a.png", cv::Mat(48, 64, CV_8UC1, cv::Scalar(90)));
  auto blank = solveHandEyeSession(dir_ + "/he");
  ASSERT_FALSE(blank.ok());
  EXPECT_NE(blank.error().find("seen in none of the 1 images"), std::string::npos) << blank.error();
}

}  // namespace
}  // namespace leaf_probe
