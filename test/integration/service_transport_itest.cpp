// The conversions behind RosMotionPlanner and RosLeafSegmentation round-trip every field (distinct values in each,
// so a field left out or swapped fails), malformed answers are refused, and a missing or silent service gives an
// error naming it within the configured time.
#include <gtest/gtest.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <thread>

#include "leaf_probe/ros/ros_job_services.h"
#include "leaf_probe/ros/service_conversions.h"

namespace leaf_probe {
namespace {

PlanResult samplePlan() {
  PlanResult r;
  r.status = PlanStatus::kSuccess;
  r.message = "via home";
  r.path = {JointVector::Constant(0.1), JointVector::Constant(-0.25), (JointVector() << 1, 2, 3, 4, 5, 6).finished()};
  r.path[1][3] = 1.0 / 3.0;  // not representable in float: must cross as float64
  r.direct = true;
  r.retreat_waypoints = 2;
  r.roadmap_waypoints = 17;
  r.edge_checks = 123456789012ull;
  r.connect_ms = 0.125;
  r.search_ms = 1.0 / 7.0;
  r.smoothing_ms = 2.5;
  r.total_ms = 3.75;
  return r;
}

void expectSamePlan(const PlanResult& a, const PlanResult& b) {
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.message, b.message);
  ASSERT_EQ(a.path.size(), b.path.size());
  for (size_t i = 0; i < a.path.size(); ++i) EXPECT_EQ(a.path[i], b.path[i]) << "waypoint " << i;
  EXPECT_EQ(a.direct, b.direct);
  EXPECT_EQ(a.retreat_waypoints, b.retreat_waypoints);
  EXPECT_EQ(a.roadmap_waypoints, b.roadmap_waypoints);
  EXPECT_EQ(a.edge_checks, b.edge_checks);
  EXPECT_EQ(a.connect_ms, b.connect_ms);
  EXPECT_EQ(a.search_ms, b.search_ms);
  EXPECT_EQ(a.smoothing_ms, b.smoothing_ms);
  EXPECT_EQ(a.total_ms, b.total_ms);
}

TEST(ServiceTransport, PlanResultRoundTrips) {
  const PlanResult r = samplePlan();
  leaf_probe::PlanPath::Response res;
  toRos(r, res);
  auto back = fromRos(res);
  ASSERT_TRUE(back.ok()) << back.error();
  expectSamePlan(r, *back);

  for (PlanStatus s : {PlanStatus::kInvalidInput, PlanStatus::kStartInCollision, PlanStatus::kGoalInCollision,
                       PlanStatus::kStartNotConnected, PlanStatus::kGoalNotConnected, PlanStatus::kNoPath}) {
    PlanResult failed;
    failed.status = s;
    failed.message = toString(s);
    failed.edge_checks = 5;
    leaf_probe::PlanPath::Response fr;
    toRos(failed, fr);
    EXPECT_FALSE(fr.success);
    auto fb = fromRos(fr);
    ASSERT_TRUE(fb.ok()) << fb.error();
    expectSamePlan(failed, *fb);
  }
}

TEST(ServiceTransport, MalformedPlanAnswersAreRefused) {
  leaf_probe::PlanPath::Response res;
  toRos(samplePlan(), res);
  auto unknown = res;
  unknown.status = 42;
  EXPECT_FALSE(fromRos(unknown).ok());
  auto inconsistent = res;
  inconsistent.success = false;
  EXPECT_FALSE(fromRos(inconsistent).ok());
  auto short_q = res;
  short_q.path[1].positions.pop_back();
  auto r = fromRos(short_q);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("waypoint 1"), std::string::npos) << r.error();
  auto three_ends = res;
  three_ends.retreat_waypoints = 3;
  r = fromRos(three_ends);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("retreat_waypoints 3"), std::string::npos) << r.error();
  auto stale = res;
  stale.status = leaf_probe::PlanPath::Response::STALE_OCCUPANCY;
  stale.success = false;
  r = fromRos(stale);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("stale"), std::string::npos) << r.error();
}

LeafSegmentation sampleSegmentation() {
  LeafSegmentation s;
  s.cloud.reset(new pcl::PointCloud<pcl::PointXYZ>);
  for (int i = 0; i < 7; ++i) s.cloud->push_back(pcl::PointXYZ(0.1f * i, -0.3f + 0.01f * i, 1.0f / (i + 3)));
  s.labels = {0, 0, -1, 1, 1, 1, -1};
  LeafSegmentInfo a;
  a.id = 0;
  a.points = 2;
  a.area_m2 = 2e-6;
  a.centroid = Eigen::Vector3d(0.05, -0.295, 1.0 / 3.5);
  a.indices = {0, 1};
  a.length_m = 0.13;
  a.width_m = 0.03;
  a.elongation = 0.13 / 0.03;
  LeafSegmentInfo b = a;
  b.id = 1;
  b.points = 3;
  b.indices = {3, 4, 5};
  b.length_m = 0.07;
  s.segments = {a, b};
  ProbeTarget c;
  c.segment = 1;
  c.position = Eigen::Vector3d(0.4, -0.26, 1.0 / 7.0);
  c.normal = Eigen::Vector3d(0.1, 0.2, 0.97).normalized();
  c.rms_m = 1.5e-4;
  c.supervoxel_points = 321;
  c.patch_radius_m = 0.0061;
  c.patch_rms_m = 2.25e-4;
  c.patch_curvature_per_m = 12.5;
  c.edge_distance_m = 0.0175;
  c.score = 0.875;
  s.candidates = {c};
  s.timings = {1.5, 2.5, 3.5, 4.5, 5.5, 17.5};
  s.rejected_clusters_size = 11;
  s.rejected_clusters_position = 12;
  s.rejected_clusters_shape = 13;
  s.rejected_clusters_soil = 14;
  s.rejected_candidates = {21, 22, 23, 24, 25};
  s.figures.soil_found = true;
  s.figures.soil_height_m = -0.41;
  s.figures.spacing_m = 0.0011;
  s.figures.noise_m = 0.00012;
  s.figures.samples = 4096;
  s.parameters.auto_resolution = true;
  s.parameters.voxel_size_m = 0.0012;
  s.parameters.normal_neighbours = 15;
  s.parameters.rg_neighbours = 7;
  s.parameters.min_cluster_points = 694;
  s.parameters.max_cluster_points = 6944;
  s.parameters.sv_voxel_resolution_m = 0.0013;
  s.parameters.sv_seed_resolution_m = 0.021;
  s.parameters.sv_min_points = 27;
  s.parameters.max_plane_rms_m = 0.00055;
  s.parameters.patch_radius_m = 0.004;
  s.empty_reason = "";
  s.warnings = {"first warning", "second"};
  return s;
}

TEST(ServiceTransport, LeafSegmentationRoundTrips) {
  const LeafSegmentation s = sampleSegmentation();
  leaf_probe::SegmentLeaves::Response res;
  toRos(s, 9, res);
  EXPECT_TRUE(res.success);
  for (const auto& m : res.segments) EXPECT_EQ(m.plant_id, 9u);
  for (const auto& m : res.candidates) EXPECT_EQ(m.plant_id, 9u);
  auto back = fromRos(res);
  ASSERT_TRUE(back.ok()) << back.error();
  const LeafSegmentation& t = *back;
  ASSERT_EQ(t.cloud->size(), s.cloud->size());
  for (size_t i = 0; i < s.cloud->size(); ++i) {
    EXPECT_EQ((*t.cloud)[i].x, (*s.cloud)[i].x);
    EXPECT_EQ((*t.cloud)[i].y, (*s.cloud)[i].y);
    EXPECT_EQ((*t.cloud)[i].z, (*s.cloud)[i].z);
  }
  EXPECT_EQ(t.labels, s.labels);
  ASSERT_EQ(t.segments.size(), s.segments.size());
  for (size_t i = 0; i < s.segments.size(); ++i) {
    const auto &x = s.segments[i], &y = t.segments[i];
    EXPECT_EQ(y.id, x.id);
    EXPECT_EQ(y.points, x.points);
    EXPECT_EQ(y.area_m2, x.area_m2);
    EXPECT_EQ(y.centroid, x.centroid);
    EXPECT_EQ(y.indices, x.indices);
    EXPECT_EQ(y.length_m, x.length_m);
    EXPECT_EQ(y.width_m, x.width_m);
    EXPECT_EQ(y.elongation, x.elongation);
  }
  ASSERT_EQ(t.candidates.size(), 1u);
  const ProbeTarget &c = s.candidates[0], &d = t.candidates[0];
  EXPECT_EQ(d.segment, c.segment);
  EXPECT_EQ(d.position, c.position);
  EXPECT_EQ(d.normal, c.normal);
  EXPECT_EQ(d.rms_m, c.rms_m);
  EXPECT_EQ(d.supervoxel_points, c.supervoxel_points);
  EXPECT_EQ(d.patch_radius_m, c.patch_radius_m);
  EXPECT_EQ(d.patch_rms_m, c.patch_rms_m);
  EXPECT_EQ(d.patch_curvature_per_m, c.patch_curvature_per_m);
  EXPECT_EQ(d.edge_distance_m, c.edge_distance_m);
  EXPECT_EQ(d.score, c.score);
  EXPECT_EQ(t.timings.preprocess_ms, s.timings.preprocess_ms);
  EXPECT_EQ(t.timings.neighbours_ms, s.timings.neighbours_ms);
  EXPECT_EQ(t.timings.normals_ms, s.timings.normals_ms);
  EXPECT_EQ(t.timings.region_growing_ms, s.timings.region_growing_ms);
  EXPECT_EQ(t.timings.supervoxels_ms, s.timings.supervoxels_ms);
  EXPECT_EQ(t.timings.total_ms, s.timings.total_ms);
  EXPECT_EQ(res.runtime_ms, s.timings.total_ms);
  EXPECT_EQ(t.rejected_clusters_size, s.rejected_clusters_size);
  EXPECT_EQ(t.rejected_clusters_position, s.rejected_clusters_position);
  EXPECT_EQ(t.rejected_clusters_shape, s.rejected_clusters_shape);
  EXPECT_EQ(t.rejected_clusters_soil, s.rejected_clusters_soil);
  EXPECT_EQ(t.rejected_candidates.small_or_rough_supervoxel, s.rejected_candidates.small_or_rough_supervoxel);
  EXPECT_EQ(t.rejected_candidates.near_edge, s.rejected_candidates.near_edge);
  EXPECT_EQ(t.rejected_candidates.rough_patch, s.rejected_candidates.rough_patch);
  EXPECT_EQ(t.rejected_candidates.curved_patch, s.rejected_candidates.curved_patch);
  EXPECT_EQ(t.rejected_candidates.tilted, s.rejected_candidates.tilted);
  EXPECT_EQ(t.figures.soil_found, s.figures.soil_found);
  EXPECT_EQ(t.figures.soil_height_m, s.figures.soil_height_m);
  EXPECT_EQ(t.figures.spacing_m, s.figures.spacing_m);
  EXPECT_EQ(t.figures.noise_m, s.figures.noise_m);
  EXPECT_EQ(t.figures.samples, s.figures.samples);
  EXPECT_EQ(t.parameters.auto_resolution, s.parameters.auto_resolution);
  EXPECT_EQ(t.parameters.voxel_size_m, s.parameters.voxel_size_m);
  EXPECT_EQ(t.parameters.normal_neighbours, s.parameters.normal_neighbours);
  EXPECT_EQ(t.parameters.rg_neighbours, s.parameters.rg_neighbours);
  EXPECT_EQ(t.parameters.min_cluster_points, s.parameters.min_cluster_points);
  EXPECT_EQ(t.parameters.max_cluster_points, s.parameters.max_cluster_points);
  EXPECT_EQ(t.parameters.sv_voxel_resolution_m, s.parameters.sv_voxel_resolution_m);
  EXPECT_EQ(t.parameters.sv_seed_resolution_m, s.parameters.sv_seed_resolution_m);
  EXPECT_EQ(t.parameters.sv_min_points, s.parameters.sv_min_points);
  EXPECT_EQ(t.parameters.max_plane_rms_m, s.parameters.max_plane_rms_m);
  EXPECT_EQ(t.parameters.patch_radius_m, s.parameters.patch_radius_m);
  EXPECT_EQ(t.empty_reason, s.empty_reason);
  EXPECT_EQ(t.warnings, s.warnings);

  LeafSegmentation empty;  // no cloud at all: an empty, consistent answer
  empty.empty_reason = "no segment passed the size filter";
  leaf_probe::SegmentLeaves::Response er;
  toRos(empty, 0, er);
  auto eb = fromRos(er);
  ASSERT_TRUE(eb.ok()) << eb.error();
  EXPECT_TRUE(eb->cloud && eb->cloud->empty());
  EXPECT_EQ(eb->empty_reason, empty.empty_reason);
}

TEST(ServiceTransport, MalformedSegmentationAnswersAreRefused) {
  leaf_probe::SegmentLeaves::Response res;
  toRos(sampleSegmentation(), 0, res);
  auto labels = res;
  labels.labels.pop_back();
  EXPECT_FALSE(fromRos(labels).ok());
  auto index = res;
  index.segments[1].indices.push_back(7);
  auto r = fromRos(index);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("outside the cloud"), std::string::npos) << r.error();
  auto failed = res;
  failed.success = false;
  failed.message = "segment_leaves: plant 0: the cloud is empty";
  r = fromRos(failed);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error(), failed.message);
}

TEST(ServiceTransport, ObstaclePointsCrossExactly) {
  const std::vector<Eigen::Vector3d> points = {{0.1, 1.0 / 3.0, -0.7}, {std::nan(""), 2.0, 1e-9}};
  auto back = fromRosXyz(toRosXyz(points));
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->size(), 2u);
  EXPECT_EQ((*back)[0], points[0]);
  EXPECT_TRUE(std::isnan((*back)[1].x()));
  EXPECT_EQ((*back)[1].y(), 2.0);
  EXPECT_FALSE(fromRosXyz({1.0, 2.0}).ok());
}

TEST(ServiceTransport, AMissingServiceIsNamed) {
  ros::NodeHandle nh;
  RosJobServicesConfig config;
  config.connect_timeout_s = 0.3;
  config.plan_service = "no_such_plan_path";
  config.obstacles_service = "no_such_add_obstacle_points";
  config.segment_service = "no_such_segment_leaves";
  auto planner = RosMotionPlanner::connect(nh, config);
  ASSERT_FALSE(planner.ok());
  EXPECT_NE(planner.error().find("/no_such_add_obstacle_points"), std::string::npos) << planner.error();
  EXPECT_NE(planner.error().find("prmce_planner"), std::string::npos) << planner.error();
  auto segmentation = RosLeafSegmentation::connect(nh, config);
  ASSERT_FALSE(segmentation.ok());
  EXPECT_NE(segmentation.error().find("/no_such_segment_leaves"), std::string::npos) << segmentation.error();
}

TEST(ServiceTransport, ASilentServiceTimesOutNamingIt) {
  // A segment_leaves that answers only after 2 s, served from its own queue and thread.
  ros::NodeHandle server_nh;
  ros::CallbackQueue queue;
  server_nh.setCallbackQueue(&queue);
  boost::function<bool(leaf_probe::SegmentLeaves::Request&, leaf_probe::SegmentLeaves::Response&)> answer_late =
      [](leaf_probe::SegmentLeaves::Request&, leaf_probe::SegmentLeaves::Response& res) {
        ros::WallDuration(2.0).sleep();
        res.success = true;
        return true;
      };
  ros::ServiceServer slow = server_nh.advertiseService("slow_segment_leaves", answer_late);
  ros::AsyncSpinner spinner(1, &queue);
  spinner.start();
  ros::NodeHandle nh;
  RosJobServicesConfig config;
  config.connect_timeout_s = 5.0;
  config.segment_service = "slow_segment_leaves";
  config.segment_timeout_s = 0.3;
  auto segmentation = RosLeafSegmentation::connect(nh, config);
  ASSERT_TRUE(segmentation.ok()) << segmentation.error();
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.push_back(pcl::PointXYZ(0.0f, 0.0f, 0.0f));
  const ros::WallTime t0 = ros::WallTime::now();
  auto r = (*segmentation)->segment(cloud, 0);
  const double waited_s = (ros::WallTime::now() - t0).toSec();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("/slow_segment_leaves did not answer within"), std::string::npos) << r.error();
  EXPECT_LT(waited_s, 1.5) << "the timeout did not cut the call short";
  spinner.stop();
}

}  // namespace
}  // namespace leaf_probe

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "service_transport_itest");
  return RUN_ALL_TESTS();
}
