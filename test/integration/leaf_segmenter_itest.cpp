// leaf_segmenter: segment_leaves on a synthetic plant returns segments and candidates on leaves and publishes
// markers; bad clouds give success = false with a message, and the node keeps serving.
#include <gtest/gtest.h>
#include <leaf_probe/SegmentLeaves.h>
#include <pcl_conversions/pcl_conversions.h>
#include <ros/ros.h>
#include <visualization_msgs/MarkerArray.h>

#include "../support/synthetic_plant.h"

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

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "leaf_segmenter_itest");
  return RUN_ALL_TESTS();
}
