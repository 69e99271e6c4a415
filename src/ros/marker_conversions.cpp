#include "leaf_probe/ros/marker_conversions.h"

#include "leaf_probe/ros/conversions.h"

namespace leaf_probe {

std_msgs::ColorRGBA toRos(const Rgba& colour) {
  std_msgs::ColorRGBA c;
  c.r = colour.r;
  c.g = colour.g;
  c.b = colour.b;
  c.a = colour.a;
  return c;
}

visualization_msgs::Marker toRos(const MarkerData& data, const std::string& frame_id, const ros::Time& stamp) {
  using M = visualization_msgs::Marker;
  M m;
  m.header.frame_id = frame_id;
  m.header.stamp = stamp;
  m.ns = data.ns;
  m.id = data.id;
  m.action = M::ADD;
  m.pose.orientation.w = 1.0;
  m.color = toRos(data.colour);
  m.text = data.text;
  switch (data.type) {
    case MarkerData::Type::kCube:
      m.type = M::CUBE;
      m.pose.position = toRosPoint(data.position);
      m.scale = toRosVector(data.scale);
      break;
    case MarkerData::Type::kText:
      m.type = M::TEXT_VIEW_FACING;
      m.pose.position = toRosPoint(data.position);
      m.scale.z = data.scale.z();
      break;
    case MarkerData::Type::kSphereList:
      m.type = M::SPHERE_LIST;
      m.scale = toRosVector(data.scale);
      break;
    case MarkerData::Type::kPoints:
      m.type = M::POINTS;
      m.scale.x = m.scale.y = data.scale.x();
      break;
    case MarkerData::Type::kLineList:
    case MarkerData::Type::kLineStrip:
      m.type = data.type == MarkerData::Type::kLineList ? M::LINE_LIST : M::LINE_STRIP;
      m.scale.x = data.scale.x();
      break;
  }
  m.points.reserve(data.points.size());
  for (const Eigen::Vector3d& p : data.points) m.points.push_back(toRosPoint(p));
  if (!data.colours.empty()) {
    m.colors.reserve(data.colours.size());
    for (const Rgba& c : data.colours) m.colors.push_back(toRos(c));
  }
  return m;
}

visualization_msgs::MarkerArray toRos(const std::vector<MarkerData>& markers, const std::string& frame_id,
                                      const ros::Time& stamp) {
  visualization_msgs::MarkerArray array;
  visualization_msgs::Marker clear;
  clear.action = visualization_msgs::Marker::DELETEALL;
  clear.header.frame_id = frame_id;
  clear.header.stamp = stamp;
  array.markers.push_back(clear);
  for (const MarkerData& m : markers) array.markers.push_back(toRos(m, frame_id, stamp));
  return array;
}

}  // namespace leaf_probe
