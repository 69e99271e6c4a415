// prmce_planner: serves plan_path (a free query succeeds, bad input gets a reason), avoids a path blocked by an
// obstacle cloud (the returned path is checked with the exact OBB validator against the very points), and
// clear_occupancy restores the direct path. The job's transport (RosMotionPlanner over add_obstacle_points and
// plan_path) gives exactly what the in-process planner on the same roadmap and points gives, refuses a plan once
// the node's occupancy changed behind it (stale revision), and refuses a node planning on another roadmap.
#include <gtest/gtest.h>

#include <leaf_probe/PlanPath.h>
#include <ros/package.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <std_srvs/Empty.h>
#include <visualization_msgs/MarkerArray.h>
#include <cstdio>

#include <random>

#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/planning/path_validator.h"
#include "leaf_probe/planning/planner_config.h"
#include "leaf_probe/planning/prmce_planner.h"
#include "leaf_probe/planning/roadmap.h"
#include "leaf_probe/probing/job_setup.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/ros_job_services.h"

#include "spin_until.h"

namespace leaf_probe {
namespace {

constexpr double kStartupTimeoutS = 120.0;  // includes building the small roadmap

class PrmcePlannerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    cloud_pub_ = nh_.advertise<sensor_msgs::PointCloud2>("test_obstacles", 1, true);
    markers_sub_ = nh_.subscribe("prmce_planner/markers", 5, &PrmcePlannerTest::onMarkers, this);
    RobotConfig robot;
    // The node's arm: the job's (robot.yaml with the shipped calibration files).
    const std::string config_dir = ros::package::getPath("leaf_probe") + "/config";
    auto arm = pipelineArmModel(config_dir + "/robot.yaml", config_dir + "/calibration", &robot);
    ASSERT_TRUE(arm.ok()) << arm.error();
    arm_ = std::move(arm).value();
    robot_ = robot;
    const auto& names = arm_->model().movingBoxes();
    for (size_t i = 0; i < names.size(); ++i) {
      if (names[i].name.rfind("probe_tip", 0) == 0) probe_ = i;
    }
  }
  void onMarkers(const visualization_msgs::MarkerArray& msg) {
    for (const auto& m : msg.markers) {
      if (m.ns == "occupied_cells") occupied_cells_ = m.points.size();
    }
    ++marker_msgs_;
  }
  bool plan(const JointVector& a, const JointVector& b, leaf_probe::PlanPath& srv) {
    srv.request.start = toRos(a);
    srv.request.goal = toRos(b);
    return ros::service::call("plan_path", srv);
  }
  void publishCloud(const std::vector<Eigen::Vector3d>& pts) {
    sensor_msgs::PointCloud2 cloud;
    cloud.header.frame_id = "base_link";
    cloud.header.stamp = ros::Time::now();
    sensor_msgs::PointCloud2Modifier mod(cloud);
    mod.setPointCloud2FieldsByString(1, "xyz");
    mod.resize(pts.size());
    sensor_msgs::PointCloud2Iterator<float> x(cloud, "x"), y(cloud, "y"), z(cloud, "z");
    for (const auto& p : pts) {
      *x = static_cast<float>(p.x());
      *y = static_cast<float>(p.y());
      *z = static_cast<float>(p.z());
      ++x, ++y, ++z;
    }
    cloud_pub_.publish(cloud);
  }
  JointVector randomFree(std::mt19937& rng) {
    for (;;) {
      JointVector q;
      for (int j = 0; j < kNumJoints; ++j) {
        q[j] = std::uniform_real_distribution<double>(robot_.sampling.lower[j], robot_.sampling.upper[j])(rng);
      }
      if (!arm_->inSelfCollision(q)) return q;
    }
  }

  ros::NodeHandle nh_;
  ros::Publisher cloud_pub_;
  ros::Subscriber markers_sub_;
  std::unique_ptr<CollisionModelArm> arm_;
  RobotConfig robot_;
  size_t probe_ = 0;  // index of the probe's box
  size_t occupied_cells_ = 0;
  int marker_msgs_ = 0;
};

TEST_F(PrmcePlannerTest, PlansAvoidsBlockedPathsAndClears) {
  ASSERT_TRUE(ros::service::waitForService("plan_path", ros::Duration(kStartupTimeoutS)))
      << "plan_path did not appear: prmce_planner did not start";
  ASSERT_TRUE(ros::service::waitForService("clear_occupancy", ros::Duration(5.0)));
  std_srvs::Empty clear;

  // Bad input: a wrong joint count is refused with a reason.
  leaf_probe::PlanPath bad;
  bad.request.start.positions = {0.0, 1.0};
  bad.request.goal = toRos(robot_.home_rad);
  ASSERT_TRUE(ros::service::call("plan_path", bad));
  EXPECT_FALSE(bad.response.success);
  EXPECT_FALSE(bad.response.message.empty());

  std::mt19937 rng(4);
  PathValidator validator(*arm_);
  int direct_ok = 0, avoided = 0;
  for (int trial = 0; trial < 25 && avoided == 0; ++trial) {
    ASSERT_TRUE(ros::service::call("clear_occupancy", clear));
    const JointVector a = randomFree(rng), b = randomFree(rng);
    leaf_probe::PlanPath free_plan;
    ASSERT_TRUE(plan(a, b, free_plan));
    if (!free_plan.response.success || free_plan.response.path.size() != 2) continue;
    ++direct_ok;
    EXPECT_GE(free_plan.response.times.total_ms, 0.0);
    // Block the direct motion: a cluster of points around the probe halfway, clear of both ends.
    std::vector<Obb> boxes;
    arm_->boxesInBase(0.5 * (a + b), boxes);
    std::vector<Eigen::Vector3d> pts;
    for (double dx = -0.03; dx <= 0.03; dx += 0.01)
      for (double dy = -0.03; dy <= 0.03; dy += 0.01)
        for (double dz = -0.03; dz <= 0.03; dz += 0.01)
          pts.push_back(boxes[probe_].center + Eigen::Vector3d(dx, dy, dz));
    const ObstaclePoints obstacle(pts);
    if (!validator.validate({a}, obstacle).ok() || !validator.validate({b}, obstacle).ok()) continue;
    const size_t before = occupied_cells_;
    occupied_cells_ = 0;
    publishCloud(pts);
    if (!spinUntil([&] { return occupied_cells_ > 0; }, 10.0)) {
      ADD_FAILURE() << "the planner did not report occupied cells after the cloud (had " << before << ")";
      break;
    }
    leaf_probe::PlanPath blocked;
    ASSERT_TRUE(plan(a, b, blocked));
    if (!blocked.response.success) continue;  // the small roadmap may have no detour here; try another motion
    EXPECT_GT(blocked.response.path.size(), 2u) << "the blocked direct path was returned";
    std::vector<JointVector> path;
    for (const auto& q : blocked.response.path) path.push_back(*fromRos(q));
    EXPECT_TRUE(validator.validate(path, obstacle).ok()) << "returned path collides with the obstacle points";
    ++avoided;
    // Clearing restores the direct path.
    ASSERT_TRUE(ros::service::call("clear_occupancy", clear));
    leaf_probe::PlanPath again;
    ASSERT_TRUE(plan(a, b, again));
    EXPECT_TRUE(again.response.success);
    EXPECT_EQ(again.response.path.size(), 2u);
  }
  EXPECT_GT(direct_ok, 0) << "no free query succeeded";
  EXPECT_EQ(avoided, 1) << "no blocked path was avoided";
}

TEST_F(PrmcePlannerTest, JobTransportMatchesTheInProcessPlanner) {
  ASSERT_TRUE(ros::service::waitForService("add_obstacle_points", ros::Duration(kStartupTimeoutS)))
      << "add_obstacle_points did not appear: prmce_planner did not start";
  // The in-process planner on the very roadmap file the node loaded.
  auto config = loadPlannerConfigFile(ros::package::getPath("leaf_probe") + "/test/data/planner_small.yaml");
  ASSERT_TRUE(config.ok()) << config.error();
  RoadmapBuildConfig build = config->roadmap;
  build.sample_lower_rad = robot_.sampling.lower;
  build.sample_upper_rad = robot_.sampling.upper;
  std::string roadmap_file;
  ASSERT_TRUE(nh_.getParam("prmce_planner/roadmap_file", roadmap_file));
  auto roadmap = loadRoadmap(roadmap_file, roadmapHash(*arm_, build), "");
  ASSERT_TRUE(roadmap.ok()) << roadmap.error();
  const uint64_t hash = roadmap->hash;
  const size_t nodes = roadmap->nodes.size();
  PrmcePlanner local(*arm_, std::move(roadmap).value(), config->online);

  RosJobServicesConfig transport;
  transport.connect_timeout_s = 10.0;
  auto connected = RosMotionPlanner::connect(nh_, transport);
  ASSERT_TRUE(connected.ok()) << connected.error();
  RosMotionPlanner& remote = **connected;
  const Status other = remote.checkRoadmap(hash ^ 1u, nodes);
  ASSERT_FALSE(other.ok());
  EXPECT_NE(other.error().find("another roadmap"), std::string::npos) << other.error();
  ASSERT_TRUE(remote.checkRoadmap(hash, nodes).ok());

  // Obstacles around the probe halfway along a few motions, as the job's fused points would be.
  std::mt19937 rng(11);
  std::vector<Eigen::Vector3d> points;
  std::vector<std::pair<JointVector, JointVector>> queries;
  for (int i = 0; i < 30; ++i) queries.emplace_back(randomFree(rng), randomFree(rng));
  for (int i = 0; i < 4; ++i) {
    std::vector<Obb> boxes;
    arm_->boxesInBase(0.5 * (queries[i].first + queries[i].second), boxes);
    for (double d = -0.03; d <= 0.03; d += 0.015) points.push_back(boxes[probe_].center + Eigen::Vector3d(d, d, -d));
  }
  local.clearOccupancy();
  const PointInsertStats expected = local.addObstaclePoints(points);
  ASSERT_TRUE(remote.clearOccupancy().ok());
  auto added = remote.addObstaclePoints(points);
  ASSERT_TRUE(added.ok()) << added.error();
  EXPECT_EQ(added->points, expected.points);
  EXPECT_EQ(added->newly_occupied, expected.newly_occupied);
  EXPECT_EQ(added->outside_grid, expected.outside_grid);
  ASSERT_GT(expected.newly_occupied, 0u);

  size_t succeeded = 0, indirect = 0;
  for (const auto& [a, b] : queries) {
    const PlanResult want = local.plan(a, b);
    const PlanResult got = remote.plan(a, b);
    EXPECT_EQ(got.status, want.status) << got.message;
    EXPECT_EQ(got.message, want.message);
    EXPECT_EQ(got.path, want.path) << "the service returned another path";
    EXPECT_EQ(got.direct, want.direct);
    EXPECT_EQ(got.roadmap_waypoints, want.roadmap_waypoints);
    EXPECT_EQ(got.edge_checks, want.edge_checks);
    EXPECT_GE(got.total_ms, 0.0);
    succeeded += want.ok();
    indirect += want.ok() && !want.direct;
  }
  EXPECT_GT(succeeded, 5u);
  EXPECT_GT(indirect, 0u) << "no query went through the roadmap: the comparison says little";
  EXPECT_EQ(remote.planTimes().round_trip_ms.size(), queries.size());

  // Another client changes the node's occupancy: the job's next plan is refused as stale by the node, the job's
  // points are sent again, and the plan runs on them (the in-process planner's answer), not on the changed grid.
  spinUntil([] { return false; }, 0.5);  // take in the markers of the updates above first
  const int markers_before = marker_msgs_;
  std::vector<Eigen::Vector3d> intruder;
  {
    std::vector<Obb> boxes;
    arm_->boxesInBase(0.5 * (queries[5].first + queries[5].second), boxes);
    for (double d = -0.03; d <= 0.03; d += 0.01) intruder.push_back(boxes[probe_].center + Eigen::Vector3d(d, -d, d));
  }
  publishCloud(intruder);
  ASSERT_TRUE(spinUntil([&] { return marker_msgs_ > markers_before; }, 10.0)) << "the cloud did not reach the node";
  const PlanResult after = remote.plan(queries[5].first, queries[5].second);
  EXPECT_EQ(remote.resyncs(), 1u) << "the node's stale occupancy was not noticed";
  const PlanResult want = local.plan(queries[5].first, queries[5].second);
  EXPECT_EQ(after.status, want.status) << after.message;
  EXPECT_EQ(after.path, want.path) << "planned on the changed occupancy";
  EXPECT_EQ(remote.plan(queries[1].first, queries[1].second).path,
            local.plan(queries[1].first, queries[1].second).path);
  EXPECT_EQ(remote.resyncs(), 1u);
}

}  // namespace
}  // namespace leaf_probe

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "prmce_planner_itest");
  ros::NodeHandle nh;
  const int result = RUN_ALL_TESTS();
  // The node built its roadmap into a per-run file (see prmce_planner.test): leave nothing behind.
  std::string roadmap_file;
  if (nh.getParam("prmce_planner/roadmap_file", roadmap_file)) std::remove(roadmap_file.c_str());
  return result;
}
