#include "leaf_probe/ros/profile_messages.h"

#include <sensor_msgs/PointField.h>

#include <string>

namespace leaf_probe {

Result<PointBufferLayout> profileLayout(const sensor_msgs::PointCloud2& msg) {
  PointBufferLayout layout;
  PointFieldLayout* targets[3] = {&layout.x, &layout.y, &layout.z};
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const sensor_msgs::PointField* found = nullptr;
    for (const auto& field : msg.fields) {
      if (field.name == names[k]) found = &field;
    }
    if (found == nullptr) return Error{std::string("profile without an ") + names[k] + " field"};
    if (found->datatype == sensor_msgs::PointField::FLOAT32) {
      targets[k]->type = PointScalar::kFloat32;
    } else if (found->datatype == sensor_msgs::PointField::FLOAT64) {
      targets[k]->type = PointScalar::kFloat64;
    } else {
      return Error{std::string("profile field ") + names[k] + " has datatype " + std::to_string(found->datatype) +
                   "; float32 (7) and float64 (8) are read"};
    }
    targets[k]->offset = found->offset;
  }
  layout.point_step = msg.point_step;
  layout.row_step = msg.row_step;
  layout.width = msg.width;
  layout.height = msg.height;
  layout.big_endian = msg.is_bigendian;
  return layout;
}

Result<DecodedProfile> decodeProfile(const sensor_msgs::PointCloud2& msg) {
  auto layout = profileLayout(msg);
  if (!layout) return Error{layout.error()};
  return decodeProfilePoints(msg.data.data(), msg.data.size(), *layout);
}

}  // namespace leaf_probe
