#include "leaf_probe/ros/leaf_segmenter_node.h"

#include <pcl_conversions/pcl_conversions.h>
#include <visualization_msgs/MarkerArray.h>

#include <stdexcept>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/ros/conversions.h"
#include "leaf_probe/ros/marker_conversions.h"
#include "leaf_probe/ros/params.h"
#include "leaf_probe/ros/service_conversions.h"

namespace leaf_probe {

namespace {

constexpr double kCandidateSphereM = 0.004;
constexpr double kNormalArrowM = 0.02;
constexpr double kPointSizeM = 0.001;

LeafSegmenterConfig loadConfig(const ros::NodeHandle& pnh) {
  const std::string path = configFilePath(pnh, "config_file", "perception.yaml");
  auto yaml = loadYamlFile(path);
  if (!yaml) throw std::invalid_argument(yaml.error());
  auto config = loadLeafSegmenterConfig((*yaml)["leaf_segmentation"], path);
  if (!config) throw std::invalid_argument(config.error());
  return *config;
}

std_msgs::ColorRGBA colour(float r, float g, float b, float a = 1.0f) {
  std_msgs::ColorRGBA c;
  c.r = r;
  c.g = g;
  c.b = b;
  c.a = a;
  return c;
}

std_msgs::ColorRGBA segmentColour(int id) {
  // The palette every marker publisher and the report share (golden-ratio hues, no red: red marks rejected points).
  return toRos(distinctColour(id));
}

visualization_msgs::MarkerArray makeMarkers(const LeafSegmentation& result, const std_msgs::Header& header) {
  visualization_msgs::MarkerArray array;
  visualization_msgs::Marker clear;
  clear.action = visualization_msgs::Marker::DELETEALL;
  array.markers.push_back(clear);

  visualization_msgs::Marker points;
  points.header = header;
  points.ns = "leaf_segments";
  points.type = visualization_msgs::Marker::POINTS;
  points.pose.orientation.w = 1.0;
  points.scale.x = points.scale.y = kPointSizeM;
  for (size_t i = 0; i < result.cloud->size(); ++i) {
    const auto& p = (*result.cloud)[i];
    geometry_msgs::Point q;
    q.x = p.x;
    q.y = p.y;
    q.z = p.z;
    points.points.push_back(q);
    points.colors.push_back(result.labels[i] >= 0 ? segmentColour(result.labels[i]) : toRos(rejectedColour()));
  }
  array.markers.push_back(points);

  visualization_msgs::Marker spheres;
  spheres.header = header;
  spheres.ns = "probe_candidates";
  spheres.type = visualization_msgs::Marker::SPHERE_LIST;
  spheres.pose.orientation.w = 1.0;
  spheres.scale.x = spheres.scale.y = spheres.scale.z = kCandidateSphereM;
  spheres.color = colour(1.0f, 1.0f, 1.0f);
  for (const auto& c : result.candidates) spheres.points.push_back(toRosPoint(c.position));
  array.markers.push_back(spheres);

  int id = 0;
  for (const auto& c : result.candidates) {
    visualization_msgs::Marker arrow;
    arrow.header = header;
    arrow.ns = "probe_normals";
    arrow.id = id++;
    arrow.type = visualization_msgs::Marker::ARROW;
    arrow.pose.orientation.w = 1.0;
    arrow.scale.x = 0.0008;  // shaft diameter
    arrow.scale.y = 0.0016;  // head diameter
    arrow.scale.z = 0.003;   // head length
    arrow.color = colour(1.0f, 1.0f, 1.0f);
    arrow.points.push_back(toRosPoint(c.position));
    arrow.points.push_back(toRosPoint(c.position + kNormalArrowM * c.normal));
    array.markers.push_back(arrow);
  }
  return array;
}

}  // namespace

LeafSegmenterNode::LeafSegmenterNode(ros::NodeHandle& nh, ros::NodeHandle& pnh) : segmenter_(loadConfig(pnh)) {
  markers_pub_ = pnh.advertise<visualization_msgs::MarkerArray>("markers", 1, true);
  service_ = nh.advertiseService("segment_leaves", &LeafSegmenterNode::onSegmentLeaves, this);
}

bool LeafSegmenterNode::onSegmentLeaves(leaf_probe::SegmentLeaves::Request& request,
                                        leaf_probe::SegmentLeaves::Response& response) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  const bool has_xyz = [&] {
    int found = 0;
    for (const auto& field : request.cloud.fields) found += field.name == "x" || field.name == "y" || field.name == "z";
    return found == 3;
  }();
  if (!has_xyz) {
    response.success = false;
    response.message = "segment_leaves: the cloud has no x/y/z fields (" + std::to_string(request.cloud.width) + " x " +
                       std::to_string(request.cloud.height) + " points)";
    return true;
  }
  pcl::fromROSMsg(request.cloud, cloud);
  auto result = segmenter_.segment(cloud);
  if (!result) {
    response.success = false;
    response.message = "segment_leaves: plant " + std::to_string(request.plant_id) + ": " + result.error();
    ROS_WARN_STREAM(response.message);
    return true;
  }
  toRos(*result, request.plant_id, response);
  response.voxel_cloud.header = request.cloud.header;
  response.message = std::to_string(result->segments.size()) + " segment(s), " +
                     std::to_string(result->candidates.size()) + " candidate(s)";
  if (!result->empty_reason.empty()) response.message += "; " + result->empty_reason;
  for (const auto& w : result->warnings) response.message += "; warning: " + w;
  ROS_INFO_STREAM("segment_leaves: plant " << request.plant_id << ": " << response.message << " in "
                                           << response.runtime_ms << " ms");
  markers_pub_.publish(makeMarkers(*result, request.cloud.header));
  return true;
}

}  // namespace leaf_probe
