// leaf_segmenter: segment_leaves on a synthetic plant returns segments and candidates on leaves and publishes
// markers; bad clouds give success = false with a message, and the node keeps serving. The job's transport
// (RosLeafSegmentation) returns exactly what the in-process LeafSegmenter with the same configuration returns.
#include <gtest/gtest.h>
#include <leaf_probe/SegmentLeaves.h>
#include <pcl_conversions/pcl_conversions.h>
#include <ros/package.h>
#include <ros/ros.h>
#include <visualization_msgs/MarkerArray.h>

#include "../support/synthetic_plant.h"

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/ros/ros_job_services.h"
#include "spin_until.h"

namespace {

using leaf_probe::spinUntil;

constexpr double kStartupTimeoutS = 30.0;

class LeafSegmenterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    markers_sub_ = nh_.subscribe("leaf_segmenter/markers", 1, &LeafSegmenterTest::onMarkers, this);
    client_ = nh_.serviceClient<leaf_probe::SegmentLeaves>("segment_leaves");
  }
  void onMarkers(const visualization_msgs::MarkerArray& msg) {
    markers_ = msg;
    ++marker_count_;
  }

  ros::NodeHandle nh_;
  ros::Subscriber markers_sub_;
  ros::ServiceClient client_;
  visualization_msgs::MarkerArray markers_;
  int marker_count_ = 0;
};

TEST_F(LeafSegmenterTest, SegmentsASyntheticPlant) {
  ASSERT_TRUE(ros::service::waitForService("segment_leaves", ros::Duration(kStartupTimeoutS)))
      << "segment_leaves did not appear: leaf_segmenter did not start";
  leaf_probe::test::SyntheticPlantOptions options;
  options.spacing_m = 0.001;
  const auto plant = leaf_probe::test::makeSyntheticPlant(options);
  leaf_probe::SegmentLeaves srv;
  srv.request.plant_id = 3;
  pcl::toROSMsg(plant.cloud, srv.request.cloud);
  srv.request.cloud.header.frame_id = "base_link";
  ASSERT_TRUE(client_.call(srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  EXPECT_GE(srv.response.segments.size(), 5u) << srv.response.message;
  ASSERT_FALSE(srv.response.candidates.empty()) << srv.response.message;
  EXPECT_GT(srv.response.runtime_ms, 0.0);
  for (const auto& s : srv.response.segments) {
    EXPECT_EQ(s.plant_id, 3u);
    EXPECT_NEAR(s.area_m2, s.points * 1e-6, 1e-12);
    EXPECT_GT(s.centroid.z, options.pot_centre.z());  // the pot rim and soil are rejected by shape and size
  }
  for (const auto& c : srv.response.candidates) {
    EXPECT_LT(c.segment_id, srv.response.segments.size());
    EXPECT_GT(c.normal.z, 0.0);
    EXPECT_LT(c.rms_m, 0.0005);
    double best = 1e9;
    for (const auto& leaf : plant.leaves) {
      best = std::min(best, leaf.distance(Eigen::Vector3d(c.position.x, c.position.y, c.position.z), nullptr));
    }
    EXPECT_LT(best, 0.0005) << "candidate off every leaf";
  }
  ASSERT_TRUE(spinUntil([&] { return marker_count_ > 0; }, 10.0)) << "no markers";
  size_t arrows = 0, spheres = 0, points = 0;
  for (const auto& m : markers_.markers) {
    arrows += m.type == visualization_msgs::Marker::ARROW && m.action == visualization_msgs::Marker::ADD;
    if (m.type == visualization_msgs::Marker::SPHERE_LIST) spheres = m.points.size();
    if (m.type == visualization_msgs::Marker::POINTS) points = m.points.size();
    if (m.action != visualization_msgs::Marker::DELETEALL) {
      EXPECT_EQ(m.header.frame_id, "base_link");
    }
  }
  EXPECT_EQ(arrows, srv.response.candidates.size());
  EXPECT_EQ(spheres, srv.response.candidates.size());
  EXPECT_GT(points, 10000u);
}

TEST_F(LeafSegmenterTest, BadCloudsAreRefusedWithAReason) {
  ASSERT_TRUE(ros::service::waitForService("segment_leaves", ros::Duration(kStartupTimeoutS)));
  leaf_probe::SegmentLeaves empty;
  pcl::toROSMsg(pcl::PointCloud<pcl::PointXYZ>(), empty.request.cloud);
  ASSERT_TRUE(client_.call(empty));
  EXPECT_FALSE(empty.response.success);
  EXPECT_NE(empty.response.message.find("empty"), std::string::npos) << empty.response.message;

  leaf_probe::SegmentLeaves no_fields;
  ASSERT_TRUE(client_.call(no_fields));
  EXPECT_FALSE(no_fields.response.success);
  EXPECT_NE(no_fields.response.message.find("x/y/z"), std::string::npos) << no_fields.response.message;

  pcl::PointCloud<pcl::PointXYZ> millimetres;
  for (int i = 0; i < 200; ++i) {
    for (int j = 0; j < 200; ++j) millimetres.push_back(pcl::PointXYZ(i * 1.0f, j * 1.0f, 300.0f));
  }
  leaf_probe::SegmentLeaves mm;
  pcl::toROSMsg(millimetres, mm.request.cloud);
  ASSERT_TRUE(client_.call(mm));
  EXPECT_FALSE(mm.response.success);
  EXPECT_NE(mm.response.message.find("millimetres"), std::string::npos) << mm.response.message;
}

TEST_F(LeafSegmenterTest, JobTransportMatchesTheInProcessSegmenter) {
  leaf_probe::RosJobServicesConfig transport;
  transport.connect_timeout_s = kStartupTimeoutS;
  auto remote = leaf_probe::RosLeafSegmentation::connect(nh_, transport);
  ASSERT_TRUE(remote.ok()) << remote.error();
  const std::string file = ros::package::getPath("leaf_probe") + "/config/perception.yaml";
  auto yaml = leaf_probe::loadYamlFile(file);
  ASSERT_TRUE(yaml.ok()) << yaml.error();
  auto config = leaf_probe::loadLeafSegmenterConfig((*yaml)["leaf_segmentation"], file);
  ASSERT_TRUE(config.ok()) << config.error();
  const leaf_probe::LeafSegmenter local(*config);

  leaf_probe::test::SyntheticPlantOptions options;
  options.spacing_m = 0.001;
  const auto plant = leaf_probe::test::makeSyntheticPlant(options);
  auto want = local.segment(plant.cloud);
  ASSERT_TRUE(want.ok()) << want.error();
  auto got = (*remote)->segment(plant.cloud, 2);
  ASSERT_TRUE(got.ok()) << got.error();
  ASSERT_FALSE(want->candidates.empty());

  ASSERT_EQ(got->cloud->size(), want->cloud->size());
  for (size_t i = 0; i < want->cloud->size(); ++i) {
    ASSERT_EQ((*got->cloud)[i].getVector3fMap(), (*want->cloud)[i].getVector3fMap()) << "point " << i;
  }
  EXPECT_EQ(got->labels, want->labels);
  ASSERT_EQ(got->segments.size(), want->segments.size());
  for (size_t i = 0; i < want->segments.size(); ++i) {
    const auto &g = got->segments[i], &w = want->segments[i];
    EXPECT_EQ(g.id, w.id);
    EXPECT_EQ(g.points, w.points);
    EXPECT_EQ(g.area_m2, w.area_m2);
    EXPECT_EQ(g.centroid, w.centroid);
    EXPECT_EQ(g.indices, w.indices);
    EXPECT_EQ(g.length_m, w.length_m);
    EXPECT_EQ(g.width_m, w.width_m);
    EXPECT_EQ(g.elongation, w.elongation);
  }
  ASSERT_EQ(got->candidates.size(), want->candidates.size());
  for (size_t i = 0; i < want->candidates.size(); ++i) {
    const auto &g = got->candidates[i], &w = want->candidates[i];
    EXPECT_EQ(g.segment, w.segment);
    EXPECT_EQ(g.position, w.position);
    EXPECT_EQ(g.normal, w.normal);
    EXPECT_EQ(g.rms_m, w.rms_m);
    EXPECT_EQ(g.supervoxel_points, w.supervoxel_points);
    EXPECT_EQ(g.patch_radius_m, w.patch_radius_m);
    EXPECT_EQ(g.patch_rms_m, w.patch_rms_m);
    EXPECT_EQ(g.patch_curvature_per_m, w.patch_curvature_per_m);
    EXPECT_EQ(g.edge_distance_m, w.edge_distance_m);
    EXPECT_EQ(g.score, w.score);
  }
  EXPECT_GT(got->timings.total_ms, 0.0);  // measured in the node: not equal to ours
  EXPECT_EQ(got->rejected_clusters_size, want->rejected_clusters_size);
  EXPECT_EQ(got->rejected_clusters_shape, want->rejected_clusters_shape);
  EXPECT_EQ(got->rejected_clusters_soil, want->rejected_clusters_soil);
  EXPECT_EQ(got->rejected_candidates.near_edge, want->rejected_candidates.near_edge);
  EXPECT_EQ(got->rejected_candidates.tilted, want->rejected_candidates.tilted);
  EXPECT_EQ(got->figures.spacing_m, want->figures.spacing_m);
  EXPECT_EQ(got->figures.soil_found, want->figures.soil_found);
  EXPECT_EQ(got->parameters.voxel_size_m, want->parameters.voxel_size_m);
  EXPECT_EQ(got->parameters.patch_radius_m, want->parameters.patch_radius_m);
  EXPECT_EQ(got->empty_reason, want->empty_reason);
  EXPECT_EQ(got->warnings, want->warnings);
  EXPECT_EQ((*remote)->segmentTimes().round_trip_ms.size(), 1u);

  // A refused cloud comes back as an error with the node's reason.
  auto refused = (*remote)->segment(pcl::PointCloud<pcl::PointXYZ>(), 4);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("leaf_segmenter"), std::string::npos) << refused.error();
}

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "leaf_segmenter_itest");
  return RUN_ALL_TESTS();
}
