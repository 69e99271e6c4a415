// kinect_mapper: capture_view on sim_kinect's mock-up (scored against the scene's ground truth by ray casting) and
// segment_plants finding its four plants; a second mapper on synthetic frames this test publishes itself (boxes
// of known geometry): the fused cloud on the boxes' surfaces, a silent topic, a camera frame without tf, an empty
// map and an imaging pose it must refuse.
#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <leaf_probe/CaptureView.h>
#include <leaf_probe/SegmentPlants.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <std_srvs/Trigger.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <atomic>
#include <cstring>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "../support/synthetic_depth.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/perception/chamber_mapper.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/sim/ray_caster.h"
#include "leaf_probe/sim/scene.h"
#include "spin_until.h"

namespace leaf_probe {
namespace {

constexpr double kStartupTimeoutS = 60.0;
const char kSyntheticFrame[] = "synthetic_camera";
const char kFrameWithoutTf[] = "camera_without_tf";
const char kOtherCameraFrame[] = "kinect2_ir_optical_frame";

std::vector<Eigen::Vector3f> pointsOf(const sensor_msgs::PointCloud2& cloud) {
  std::vector<Eigen::Vector3f> out;
  if (cloud.width * cloud.height == 0) return out;
  for (sensor_msgs::PointCloud2ConstIterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z"); x != x.end();
       ++x, ++y, ++z) {
    out.emplace_back(*x, *y, *z);
  }
  return out;
}

bool waitForService(const std::string& name) {
  return ros::service::waitForService(name, ros::Duration(kStartupTimeoutS));
}

// ------------------------------------------------------------------------------------------------------------------
// The mock-up seen from above by sim_kinect (fixed pose, static tf), arm at home for the self-filter.

TEST(KinectMapperMockup, CaptureViewMapsTheSceneAndSegmentPlantsFindsTheFourPlants) {
  ros::NodeHandle nh;
  ASSERT_TRUE(waitForService("/capture_view"));
  std::mutex mutex;
  sensor_msgs::PointCloud2 latched;
  bool got_cloud = false;
  ros::Subscriber sub =
      nh.subscribe<sensor_msgs::PointCloud2>("/chamber_cloud", 1, [&](const sensor_msgs::PointCloud2ConstPtr& msg) {
        std::lock_guard<std::mutex> lock(mutex);
        if (msg->width > 0) {
          latched = *msg;
          got_cloud = true;
        }
      });

  leaf_probe::SegmentPlants before;
  before.request.num_plants = 4;
  ASSERT_TRUE(ros::service::call("/segment_plants", before));
  EXPECT_FALSE(before.response.success);
  EXPECT_NE(before.response.message.find("map is empty"), std::string::npos) << before.response.message;

  leaf_probe::CaptureView capture;
  const ros::Time call_time = ros::Time::now();
  ASSERT_TRUE(ros::service::call("/capture_view", capture));
  ASSERT_TRUE(capture.response.success) << capture.response.message;
  EXPECT_GT(capture.response.stamp, call_time);
  EXPECT_EQ(capture.response.cloud.header.frame_id, "base_link");
  const std::vector<Eigen::Vector3f> cloud = pointsOf(capture.response.cloud);
  ASSERT_EQ(cloud.size(), capture.response.total_points);
  ASSERT_GT(cloud.size(), 5000u);
  EXPECT_GT(capture.response.self_filtered, 0u);  // the chamber floor and walls are fixed boxes of the robot model
  const Isometry T_base_camera = fromRos(capture.response.camera_pose);
  EXPECT_LT((T_base_camera.translation() - Eigen::Vector3d(0.85, 0.0, 0.9)).norm(), 1e-6);
  EXPECT_LT(T_base_camera.linear().col(2).dot(-Eigen::Vector3d::UnitZ()) - 1.0, 1e-6);  // looking down

  // Scored against the world: each point lies on the scene's surface along its ray from the camera, within the
  // Kinect noise at this range (sigma ~1 cm).
  auto scene_config = loadSceneFile(sceneFilePath("mockup_four_plants"));
  ASSERT_TRUE(scene_config.ok()) << scene_config.error();
  auto scene = buildScene(*scene_config);
  ASSERT_TRUE(scene.ok()) << scene.error();
  auto caster = RayCaster::create(scene->mesh);
  ASSERT_TRUE(caster.ok()) << caster.error();
  const Eigen::Vector3f origin = T_base_camera.translation().cast<float>();
  size_t checked = 0, on_surface = 0;
  for (size_t i = 0; i < cloud.size(); i += 7) {
    const Eigen::Vector3f ray = cloud[i] - origin;
    const RayHit hit = (*caster)->intersect(origin, ray.normalized());
    ++checked;
    on_surface += hit.hit && std::abs(hit.distance_m - ray.norm()) < 0.03f;
  }
  EXPECT_GT(static_cast<double>(on_surface) / checked, 0.97) << on_surface << " of " << checked;

  // The OctoMap comes along (the job's KinectSpace): halfway along each ray the camera saw free space; 6 cm behind
  // a point, along its ray, mostly space it never saw (leaves' and pots' shadows).
  auto seen =
      KinectSpace::fromOctomapBinary(std::string(capture.response.octomap.begin(), capture.response.octomap.end()));
  ASSERT_TRUE(seen.ok()) << seen.error();
  EXPECT_DOUBLE_EQ(seen->resolution(), 0.02);
  size_t midway_free = 0, behind_free = 0;
  for (size_t i = 0; i < cloud.size(); i += 7) {
    const Eigen::Vector3d p = cloud[i].cast<double>(), o = origin.cast<double>();
    midway_free += seen->seenFree(o + 0.5 * (p - o));
    behind_free += seen->seenFree(p + 0.06 * (p - o).normalized());
  }
  EXPECT_GT(static_cast<double>(midway_free) / checked, 0.99) << midway_free << " of " << checked;
  EXPECT_LT(static_cast<double>(behind_free) / checked, 0.2) << behind_free << " of " << checked;

  ASSERT_TRUE(spinUntil(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        return got_cloud;
      },
      10.0))
      << "nothing latched on /chamber_cloud";
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(latched.width, capture.response.cloud.width);
    EXPECT_EQ(latched.header.frame_id, "base_link");
  }

  leaf_probe::SegmentPlants plants;
  plants.request.num_plants = 4;
  ASSERT_TRUE(ros::service::call("/segment_plants", plants));
  ASSERT_TRUE(plants.response.success) << plants.response.message;
  ASSERT_EQ(plants.response.plants.size(), 4u);
  EXPECT_EQ(plants.response.map_points, capture.response.total_points);
  ASSERT_EQ(scene->plant_origins.size(), 4u);
  std::vector<Eigen::Vector3d> truth = scene->plant_origins;
  std::sort(truth.begin(), truth.end(), [](const auto& a, const auto& b) { return a.y() < b.y(); });
  for (size_t i = 0; i < 4; ++i) {
    const auto& region = plants.response.plants[i];
    EXPECT_EQ(region.id, i);
    const Eigen::Vector3d centroid = fromRos(region.centroid);
    EXPECT_LT((centroid.head<2>() - truth[i].head<2>()).norm(), 0.06) << "plant " << i << ": " << centroid.transpose();
    EXPECT_LE(region.min_corner.y, truth[i].y());
    EXPECT_GE(region.max_corner.y, truth[i].y());
    EXPECT_GT(region.points, 1000u);
    if (i > 0) {
      EXPECT_GT(region.centroid.y, plants.response.plants[i - 1].centroid.y);
    }
  }

  leaf_probe::CaptureView move;
  move.request.imaging_pose.positions = {0.0, -1.5, 1.5, 0.0, 1.5, 0.0};
  ASSERT_TRUE(ros::service::call("/capture_view", move));
  EXPECT_FALSE(move.response.success);
  EXPECT_NE(move.response.message.find("imaging_pose is not supported"), std::string::npos) << move.response.message;
}

// ------------------------------------------------------------------------------------------------------------------
// Synthetic frames: a floor and a box, seen from 0.9 m above (the second mapper, namespace /synthetic).

/// Where the fake camera publishes and what it is: the mapper in namespace `ns` reads `topics`/image_depth_rect and
/// `topics`/camera_info (by its own name or a remap, as bringup.launch's depth_topic and info_topic make).
struct SyntheticCamera {
  std::string ns;
  std::string topics;
  std::string frame;
  PinholeIntrinsics intrinsics;
};

/// One publisher per topic for the whole test process. A fixture that advertised its topics anew after the last one
/// had unadvertised them left the mapper (the same publisher URI, its old connection still closing) without a
/// connection to one of the two for over a second, about one run in four: a capture then timed out while the images
/// kept arriving.
template <typename M>
ros::Publisher persistentPublisher(ros::NodeHandle& nh, const std::string& topic) {
  static auto* publishers = new std::map<std::string, ros::Publisher>;  // never destroyed: outlives every fixture
  auto it = publishers->find(topic);
  if (it == publishers->end()) it = publishers->emplace(topic, nh.advertise<M>(topic, 2)).first;
  return it->second;
}

class KinectMapperSynthetic : public ::testing::Test {
 protected:
  static constexpr double kBoxTopM = 0.3;
  /// iai_kinect2's sd images (the IR camera), at half size to keep the test quick.
  virtual SyntheticCamera camera() const {
    return {"/synthetic", "/synthetic/kinect2/sd", kSyntheticFrame, test::kinectIntrinsics(0.5)};
  }
  const std::vector<test::Aabb> scene_ = {{{-3.0, -3.0, -0.05}, {3.0, 3.0, 0.0}},
                                          {{0.05, -0.1, 0.0}, {0.25, 0.1, kBoxTopM}}};

  void SetUp() override {
    camera_ = camera();
    T_base_camera_ = test::lookAt({0.0, 0.0, 0.9}, {0.1, 0.0, 0.0});
    geometry_msgs::TransformStamped t = tf2::eigenToTransform(T_base_camera_);
    t.header.frame_id = "base_link";
    t.header.stamp = ros::Time::now();
    t.child_frame_id = camera_.frame;
    broadcaster_.sendTransform(t);
    const DepthImage depth = test::renderBoxes(scene_, T_base_camera_, camera_.intrinsics);
    image_.encoding = sensor_msgs::image_encodings::TYPE_16UC1;
    image_.width = static_cast<uint32_t>(depth.intrinsics.width_px);
    image_.height = static_cast<uint32_t>(depth.intrinsics.height_px);
    image_.step = image_.width * 2;
    image_.data.resize(depth.depth_mm.size() * 2);
    std::memcpy(image_.data.data(), depth.depth_mm.data(), image_.data.size());
    // The same frame as 32FC1 metres (NaN = no return), as some drivers publish it.
    image_metres_ = image_;
    image_metres_.encoding = sensor_msgs::image_encodings::TYPE_32FC1;
    image_metres_.step = image_.width * 4;
    std::vector<float> metres(depth.depth_mm.size());
    for (size_t i = 0; i < metres.size(); ++i) {
      metres[i] = depth.depth_mm[i] > 0 ? depth.depth_mm[i] * 1e-3f : std::nanf("");
    }
    image_metres_.data.resize(metres.size() * 4);
    std::memcpy(image_metres_.data.data(), metres.data(), image_metres_.data.size());
    const PinholeIntrinsics& k = depth.intrinsics;
    info_.width = image_.width;
    info_.height = image_.height;
    info_.K = {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0};
    image_pub_ = persistentPublisher<sensor_msgs::Image>(nh_, camera_.topics + "/image_depth_rect");
    info_pub_ = persistentPublisher<sensor_msgs::CameraInfo>(nh_, camera_.topics + "/camera_info");
    publisher_ = std::thread([this] {
      ros::WallRate rate(10.0);
      while (running_ && ros::ok()) {
        if (publishing_) {
          sensor_msgs::Image image = metres_ ? image_metres_ : image_;
          sensor_msgs::CameraInfo info = info_;
          image.header.stamp = info.header.stamp = ros::Time::now();
          image.header.frame_id = info.header.frame_id = frame_.load() ? camera_.frame : kFrameWithoutTf;
          if (info_of_other_frame_) info.header.frame_id = kOtherCameraFrame;
          info_pub_.publish(info);
          image_pub_.publish(image);
        }
        rate.sleep();  // the frame clock of this fake camera, not a wait for a result
      }
    });
    ASSERT_TRUE(waitForService(camera_.ns + "/capture_view"));
    std_srvs::Trigger clear;
    ASSERT_TRUE(ros::service::call(camera_.ns + "/clear_map", clear));
    ASSERT_TRUE(clear.response.success);
  }
  void TearDown() override {
    running_ = false;
    publisher_.join();
  }

  void checkGeometry(const leaf_probe::CaptureView& srv) const;
  leaf_probe::CaptureView capture() {
    leaf_probe::CaptureView srv;
    EXPECT_TRUE(ros::service::call(camera_.ns + "/capture_view", srv));
    return srv;
  }

  SyntheticCamera camera_;
  ros::NodeHandle nh_;
  tf2_ros::StaticTransformBroadcaster broadcaster_;
  Isometry T_base_camera_;
  sensor_msgs::Image image_, image_metres_;
  sensor_msgs::CameraInfo info_;
  ros::Publisher image_pub_, info_pub_;
  std::atomic<bool> running_{true}, publishing_{true}, frame_{true}, metres_{false}, info_of_other_frame_{false};
  std::thread publisher_;
};

TEST_F(KinectMapperSynthetic, TheFusedCloudLiesOnTheBoxesSurfaces) { checkGeometry(capture()); }

TEST_F(KinectMapperSynthetic, DepthInMetresGivesTheSameMap) {
  const size_t millimetres = capture().response.total_points;
  std_srvs::Trigger clear;
  ASSERT_TRUE(ros::service::call("/synthetic/clear_map", clear));
  metres_ = true;
  const leaf_probe::CaptureView srv = capture();
  checkGeometry(srv);
  EXPECT_EQ(srv.response.total_points, millimetres);
}

// iai_kinect2's qhd (960x540) and hd (1920x1080) depth images are registered to the colour camera: its frame and
// its intrinsics (the bridge's defaults: f = 1081.37 px at hd). The mappers in /qhd and /hd read them through the
// remaps bringup.launch's depth_topic and info_topic make (kinect_mapper.test).
PinholeIntrinsics kinect2ColourIntrinsics(double scale) {
  return PinholeIntrinsics{static_cast<int>(std::lround(1920 * scale)),
                           static_cast<int>(std::lround(1080 * scale)),
                           1081.37 * scale,
                           1081.37 * scale,
                           959.5 * scale,
                           539.5 * scale};
}

class KinectMapperQhd : public KinectMapperSynthetic {
 protected:
  SyntheticCamera camera() const override {
    return {"/qhd", "/kinect2/qhd", "kinect2_rgb_optical_frame", kinect2ColourIntrinsics(0.5)};
  }
};

class KinectMapperHd : public KinectMapperSynthetic {
 protected:
  SyntheticCamera camera() const override {
    return {"/hd", "/kinect2/hd", "kinect2_rgb_optical_frame", kinect2ColourIntrinsics(1.0)};
  }
};

TEST_F(KinectMapperQhd, TheFusedCloudLiesOnTheBoxesSurfaces) {
  const leaf_probe::CaptureView srv = capture();
  checkGeometry(srv);
  // Roughly the pixels on the scene at this resolution (over 4x the half-size sd image's), before fusion thins them.
  EXPECT_GT(srv.response.total_points, 100000u);
}

TEST_F(KinectMapperHd, TheFusedCloudLiesOnTheBoxesSurfaces) { checkGeometry(capture()); }

TEST_F(KinectMapperQhd, ACameraInfoOfAnotherCameraIsRefusedNamingBothFrames) {
  // The qhd image with the sd camera_info (the IR camera's): back-projected with the wrong intrinsics, it would put
  // every point off. It is refused, naming both frames.
  info_of_other_frame_ = true;
  const leaf_probe::CaptureView srv = capture();
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("depth image in frame 'kinect2_rgb_optical_frame' but its camera_info in '" +
                                      std::string(kOtherCameraFrame) + "'"),
            std::string::npos)
      << srv.response.message;
}

void KinectMapperSynthetic::checkGeometry(const leaf_probe::CaptureView& srv) const {
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_GT(srv.response.flying_pixels, 0u);  // the box's edges
  EXPECT_EQ(srv.response.self_filtered, 0u);  // ~self_filter false
  EXPECT_LT((fromRos(srv.response.camera_pose).matrix() - T_base_camera_.matrix()).norm(), 1e-6);
  const std::vector<Eigen::Vector3f> cloud = pointsOf(srv.response.cloud);
  ASSERT_EQ(cloud.size(), srv.response.total_points);
  ASSERT_GT(cloud.size(), 10000u);
  size_t on_top = 0;
  for (const Eigen::Vector3f& p : cloud) {
    double d = 1e9;
    for (const auto& box : scene_) d = std::min(d, box.surfaceDistance(p.cast<double>()));
    ASSERT_LT(d, 0.004) << p.transpose();
    on_top += std::abs(p.z() - kBoxTopM) < 0.002;
  }
  EXPECT_GT(on_top, 1000u);
}

TEST_F(KinectMapperSynthetic, ASilentTopicIsATimeoutNamingTheTopic) {
  publishing_ = false;
  const leaf_probe::CaptureView srv = capture();
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("no Kinect frame on /synthetic/kinect2/sd/image_depth_rect within 1.00 s"),
            std::string::npos)
      << srv.response.message;
}

TEST_F(KinectMapperSynthetic, ACameraFrameWithoutTfIsATfErrorNamingFramesAndStamp) {
  frame_ = false;
  const leaf_probe::CaptureView srv = capture();
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(
      srv.response.message.find(std::string("no transform base_link <- ") + kFrameWithoutTf + " at the image stamp "),
      std::string::npos)
      << srv.response.message;
  leaf_probe::SegmentPlants plants;
  plants.request.num_plants = 1;
  ASSERT_TRUE(ros::service::call("/synthetic/segment_plants", plants));
  EXPECT_FALSE(plants.response.success);  // nothing was added
  EXPECT_NE(plants.response.message.find("map is empty"), std::string::npos) << plants.response.message;
}

TEST_F(KinectMapperSynthetic, TheSelfFilterWithoutJointStatesIsAnError) {
  ASSERT_TRUE(waitForService("/nojoints/capture_view"));
  leaf_probe::CaptureView srv;
  ASSERT_TRUE(ros::service::call("/nojoints/capture_view", srv));
  EXPECT_FALSE(srv.response.success);
  EXPECT_NE(srv.response.message.find("self-filter: no joint state received on /nobody_publishes_joint_states"),
            std::string::npos)
      << srv.response.message;
}

TEST_F(KinectMapperSynthetic, ClearMapEmptiesTheMap) {
  ASSERT_TRUE(capture().response.success);
  std_srvs::Trigger clear;
  ASSERT_TRUE(ros::service::call("/synthetic/clear_map", clear));
  EXPECT_TRUE(clear.response.success);
  EXPECT_NE(clear.response.message.find("1 views"), std::string::npos) << clear.response.message;
  leaf_probe::SegmentPlants plants;
  plants.request.num_plants = 1;
  ASSERT_TRUE(ros::service::call("/synthetic/segment_plants", plants));
  EXPECT_FALSE(plants.response.success);
  EXPECT_EQ(plants.response.map_points, 0u);
}

}  // namespace
}  // namespace leaf_probe

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "kinect_mapper_itest");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
