// sweep_assembler: profiles of a known plane published on `profiles` are placed by assemble_sweep, both by the
// speed profile (Eq. 1) and by flange poses from tf, and the plane comes back; an empty window is an error; profiles
// in a frame tf does not know are refused, naming it (SweepAssemblerNode.*, sweep_assembler.test).
// SweepAssemblerArrival.* (sweep_assembler_arrival.test: ~profile_stamps arrival, ~profile_frame set): a plane tilted
// along the sweep, published as keyence_experimental does (pcl::PointXYZ, +Inf out of range, its own frame name,
// every other line of a 2 kHz sensor, stamped on arrival 8 +- 3 ms late), is placed at the measured 1 kHz with the
// jitter measured, flat to its fit (the re-timing's precision itself is profile_input_test's).
#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <leaf_probe/AssembleSweep.h>
#include <pcl_conversions/pcl_conversions.h>
#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <random>

#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/ros/conversions.h"

namespace {

constexpr double kStartupTimeoutS = 30.0;
constexpr double kScanRateHz = 2000.0;
constexpr int kLines = 1200;
constexpr int kPoints = 400;
const double kStartStampS = 1000.0;

leaf_probe::SweepMotion motion() {
  leaf_probe::SweepMotion m;
  m.T_base_flange_start.linear() = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  m.T_base_flange_start.translation() = Eigen::Vector3d(0.8, -0.1, 0.0);
  m.direction_base = Eigen::Vector3d::UnitX();
  m.length_m = 0.05;
  m.speed_mps = 0.1;
  m.accel_mps2 = 1.0;
  m.decel_mps2 = 1.0;
  return m;
}

leaf_probe::Isometry flangeAt(double t) {
  leaf_probe::Isometry T = motion().T_base_flange_start;
  T.pretranslate(leaf_probe::sweepDisplacement(motion(), t) * Eigen::Vector3d::UnitX());
  return T;
}

// T_flange_scanner of config/perception.yaml.
leaf_probe::Isometry flangeScanner() {
  leaf_probe::Isometry T = leaf_probe::Isometry::Identity();
  T.linear() << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  T.translation() = Eigen::Vector3d(0.076, 0.0, 0.094);
  return T;
}

constexpr double kPlaneZ = -0.40;  // a horizontal plane ~0.3 m below the scanner

// /tf, once sweep_assembler's listener is connected: a flange pose sent before would be lost, and the lines taken
// then would have none.
ros::Publisher tfPublisher(ros::NodeHandle& nh) {
  ros::Publisher pub = nh.advertise<tf2_msgs::TFMessage>("/tf", 100);
  const ros::WallTime wait_end = ros::WallTime::now() + ros::WallDuration(kStartupTimeoutS);
  while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < wait_end) ros::WallDuration(0.01).sleep();
  return pub;
}

void publishFlange(ros::Publisher& tf, double stamp_s, double t) {
  geometry_msgs::TransformStamped T = tf2::eigenToTransform(flangeAt(t));
  T.header.frame_id = "base_link";
  T.child_frame_id = "flange";
  T.header.stamp = ros::Time(stamp_s);
  tf2_msgs::TFMessage msg;
  msg.transforms.push_back(T);
  tf.publish(msg);
}

TEST(SweepAssemblerNode, AssemblesAKnownPlane) {
  ros::NodeHandle nh;
  ASSERT_TRUE(ros::service::waitForService("assemble_sweep", ros::Duration(kStartupTimeoutS)))
      << "assemble_sweep did not appear: sweep_assembler did not start";
  auto client = nh.serviceClient<leaf_probe::AssembleSweep>("assemble_sweep");
  leaf_probe::AssembleSweep empty;
  empty.request.start_stamp = ros::Time(1.0);
  empty.request.end_stamp = ros::Time(2.0);
  ASSERT_TRUE(client.call(empty));
  EXPECT_FALSE(empty.response.success);
  EXPECT_NE(empty.response.message.find("no profile"), std::string::npos) << empty.response.message;

  ros::Publisher pub = nh.advertise<sensor_msgs::PointCloud2>("profiles", kLines);
  ros::Publisher tf = tfPublisher(nh);
  ASSERT_GT(tf.getNumSubscribers(), 0u);
  const ros::WallTime wait_end = ros::WallTime::now() + ros::WallDuration(kStartupTimeoutS);
  while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < wait_end) ros::WallDuration(0.01).sleep();
  ASSERT_GT(pub.getNumSubscribers(), 0u);
  for (int n = 0; n < kLines; ++n) {
    const double t = n / kScanRateHz;
    const leaf_probe::Isometry T_base_scanner = flangeAt(t) * flangeScanner();
    pcl::PointCloud<pcl::PointXYZ> line;
    for (int i = 0; i < kPoints; ++i) {
      const double alpha = -0.3 + 0.6 * i / (kPoints - 1);
      const Eigen::Vector3d ray_scanner(std::sin(alpha), 0.0, std::cos(alpha));
      const Eigen::Vector3d ray = T_base_scanner.linear() * ray_scanner;
      const double range = (kPlaneZ - T_base_scanner.translation().z()) / ray.z();
      const Eigen::Vector3f q = (range * ray_scanner).cast<float>();
      line.push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
    }
    sensor_msgs::PointCloud2 msg;
    pcl::toROSMsg(line, msg);
    msg.header.frame_id = "profilometer_optical_frame";
    msg.header.stamp = ros::Time(kStartStampS + t);
    pub.publish(msg);
    if (n % 16 == 0) publishFlange(tf, kStartStampS + t, t);
  }
  publishFlange(tf, kStartStampS + kLines / kScanRateHz, kLines / kScanRateHz);

  leaf_probe::AssembleSweep srv;
  srv.request.start_stamp = ros::Time(kStartStampS);
  srv.request.placement = "speed_profile";
  srv.request.T_base_flange_start = leaf_probe::toRos(motion().T_base_flange_start);
  srv.request.direction = leaf_probe::toRosVector(Eigen::Vector3d::UnitX());
  srv.request.length_m = motion().length_m;
  srv.request.speed_mps = motion().speed_mps;
  srv.request.accel_mps2 = motion().accel_mps2;
  srv.request.decel_mps2 = motion().decel_mps2;
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(20.0);
  while (ros::WallTime::now() < end) {
    ASSERT_TRUE(client.call(srv));
    if (srv.response.success && srv.response.lines == static_cast<uint32_t>(kLines)) break;
    ros::WallDuration(0.1).sleep();
  }
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_EQ(srv.response.lines, static_cast<uint32_t>(kLines)) << "profiles were lost";
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromROSMsg(srv.response.cloud, cloud);
  EXPECT_EQ(srv.response.cloud.header.frame_id, "base_link");
  ASSERT_GT(cloud.size(), 1000u);
  float x_lo = 1e9f, x_hi = -1e9f;
  for (const auto& p : cloud) {
    EXPECT_NEAR(p.z, kPlaneZ, 2e-4);
    x_lo = std::min(x_lo, p.x);
    x_hi = std::max(x_hi, p.x);
  }
  EXPECT_NEAR(x_hi - x_lo, motion().length_m, 0.003);

  leaf_probe::AssembleSweep measured = srv;
  measured.request.placement = "measured_poses";
  ASSERT_TRUE(client.call(measured));
  ASSERT_TRUE(measured.response.success) << measured.response.message;
  pcl::PointCloud<pcl::PointXYZ> measured_cloud;
  pcl::fromROSMsg(measured.response.cloud, measured_cloud);
  EXPECT_NEAR(static_cast<double>(measured_cloud.size()), static_cast<double>(cloud.size()), 0.02 * cloud.size());
  for (const auto& p : measured_cloud) EXPECT_NEAR(p.z, kPlaneZ, 2e-4);
}

// A tilted plane z = kTiltZ0 + kTilt * x in base_link: an error along the sweep shows in z.
constexpr double kTilt = 0.5;
constexpr double kTiltZ0 = -0.80;

pcl::PointCloud<pcl::PointXYZ> tiltedPlaneLine(const leaf_probe::Isometry& T_base_scanner, bool keyence) {
  pcl::PointCloud<pcl::PointXYZ> line;
  const Eigen::Vector3d n(-kTilt, 0.0, 1.0);
  for (int i = 0; i < kPoints; ++i) {
    const double alpha = -0.3 + 0.6 * i / (kPoints - 1);
    const Eigen::Vector3d ray_scanner(std::sin(alpha), 0.0, std::cos(alpha));
    const Eigen::Vector3d ray = T_base_scanner.linear() * ray_scanner;
    const Eigen::Vector3d o = T_base_scanner.translation();
    const double range = (kTiltZ0 - n.dot(o)) / n.dot(ray);
    Eigen::Vector3f q = (range * ray_scanner).cast<float>();
    if (keyence && i % 7 == 0) q = Eigen::Vector3f(q.x(), 0.0f, std::numeric_limits<float>::infinity());
    line.push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
  }
  return line;
}

// RMS distance of the points to their own least-squares plane.
double planeScatter(const pcl::PointCloud<pcl::PointXYZ>& cloud) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : cloud) mean += Eigen::Vector3d(p.x, p.y, p.z);
  mean /= cloud.size();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : cloud) {
    const Eigen::Vector3d d = Eigen::Vector3d(p.x, p.y, p.z) - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov / cloud.size());
  return std::sqrt(eig.eigenvalues()(0));
}

ros::Publisher profilePublisher(ros::NodeHandle& nh) {
  ros::Publisher pub = nh.advertise<sensor_msgs::PointCloud2>("profiles", kLines);
  const ros::WallTime wait_end = ros::WallTime::now() + ros::WallDuration(kStartupTimeoutS);
  while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < wait_end) ros::WallDuration(0.01).sleep();
  return pub;
}

// A driver whose frame is not in tf: nothing is placed, and the answer names the frame and the parameter to set.
TEST(SweepAssemblerNode, RefusesProfilesInAFrameTfDoesNotKnow) {
  ros::NodeHandle nh;
  ASSERT_TRUE(ros::service::waitForService("assemble_sweep", ros::Duration(kStartupTimeoutS)));
  auto client = nh.serviceClient<leaf_probe::AssembleSweep>("assemble_sweep");
  ros::Publisher pub = profilePublisher(nh);
  ASSERT_GT(pub.getNumSubscribers(), 0u);
  constexpr double kStart = 3000.0;
  for (int n = 0; n < 50; ++n) {
    sensor_msgs::PointCloud2 msg;
    pcl::toROSMsg(tiltedPlaneLine(flangeAt(0.0) * flangeScanner(), true), msg);
    msg.header.frame_id = "sensor_optical_frame";
    msg.header.stamp = ros::Time(kStart + n / kScanRateHz);
    pub.publish(msg);
  }
  leaf_probe::AssembleSweep srv;
  srv.request.start_stamp = ros::Time(kStart);
  srv.request.end_stamp = ros::Time(kStart + 1.0);
  srv.request.placement = "measured_poses";
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(20.0);
  while (ros::WallTime::now() < end) {
    ASSERT_TRUE(client.call(srv));
    if (srv.response.message.find("no profile buffered") == std::string::npos) break;
    ros::WallDuration(0.1).sleep();
  }
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("'sensor_optical_frame'"), std::string::npos) << srv.response.message;
  EXPECT_NE(srv.response.message.find("profile_frame"), std::string::npos) << srv.response.message;
}

TEST(SweepAssemblerArrival, ReTimesKeyenceStyleProfilesStampedOnArrival) {
  ros::NodeHandle nh;
  ASSERT_TRUE(ros::service::waitForService("assemble_sweep", ros::Duration(kStartupTimeoutS)))
      << "assemble_sweep did not appear: sweep_assembler did not start";
  auto client = nh.serviceClient<leaf_probe::AssembleSweep>("assemble_sweep");
  ros::Publisher pub = profilePublisher(nh);
  ASSERT_GT(pub.getNumSubscribers(), 0u);
  ros::Publisher tf = tfPublisher(nh);
  ASSERT_GT(tf.getNumSubscribers(), 0u);
  constexpr double kStart = 2000.0, kLatency = 0.008, kJitter = 0.003;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  double arrival = 0.0;
  int published = 0;
  for (int n = 0; n < kLines; n += 2) {  // the driver polls every other line of the 2 kHz sensor
    const double t = n / kScanRateHz;
    pcl::PointCloud<pcl::PointXYZ> line = tiltedPlaneLine(flangeAt(t) * flangeScanner(), true);
    arrival = std::max(arrival + 1e-6, kStart + t + std::max(0.0005, kLatency + kJitter * noise(rng)));
    line.header.frame_id = "sensor_optical_frame";
    line.header.stamp = static_cast<uint64_t>(std::llround(arrival * 1e6));  // PCL stamps are microseconds
    sensor_msgs::PointCloud2 msg;
    pcl::toROSMsg(line, msg);
    ASSERT_EQ(msg.point_step, 16u);  // PCL's padded PointXYZ, as the driver publishes it
    pub.publish(msg);
    ++published;
    if (n % 16 == 0) publishFlange(tf, kStart + t, t);
  }
  publishFlange(tf, kStart + kLines / kScanRateHz + 0.05, kLines / kScanRateHz + 0.05);

  leaf_probe::AssembleSweep srv;
  // The node has no calibrated offset here: the window is by arrival stamps.
  srv.request.start_stamp = ros::Time(kStart);
  srv.request.end_stamp = ros::Time(kStart + kLines / kScanRateHz + 0.02);
  srv.request.placement = "measured_poses";
  const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(20.0);
  while (ros::WallTime::now() < end) {
    ASSERT_TRUE(client.call(srv));
    if (srv.response.success && srv.response.lines + 4 >= static_cast<uint32_t>(published)) break;
    ros::WallDuration(0.1).sleep();
  }
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_GE(srv.response.lines + 4, static_cast<uint32_t>(published)) << srv.response.message;
  EXPECT_NE(srv.response.message.find("re-timed"), std::string::npos) << srv.response.message;
  EXPECT_NEAR(srv.response.line_period_s, 2.0 / kScanRateHz, 0.02 / kScanRateHz);
  EXPECT_GT(srv.response.stamp_jitter_s, 0.5 * kJitter);
  EXPECT_LT(srv.response.stamp_jitter_s, 1.5 * kJitter);
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromROSMsg(srv.response.cloud, cloud);
  ASSERT_GT(cloud.size(), 1000u);
  // Every point on the plane, none misread from the padding or placed from an infinite z.
  const double scatter = planeScatter(cloud);
  EXPECT_LT(scatter, 0.2e-3) << "points scatter " << scatter * 1e3 << " mm about their plane";
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "sweep_assembler_itest");
  return RUN_ALL_TESTS();
}
