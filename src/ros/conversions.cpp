#include "leaf_probe/ros/conversions.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace leaf_probe {

Result<JointVector> fromRos(const leaf_probe::JointConfiguration& msg) {
  if (msg.positions.size() != static_cast<size_t>(kNumJoints)) {
    return Error{"expected " + std::to_string(kNumJoints) + " joint positions, got " +
                 std::to_string(msg.positions.size())};
  }
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i) {
    if (!std::isfinite(msg.positions[i])) return Error{"joint " + std::to_string(i + 1) + " is not finite"};
    q[i] = msg.positions[i];
  }
  return q;
}

leaf_probe::JointConfiguration toRos(const JointVector& q) {
  leaf_probe::JointConfiguration msg;
  msg.positions.assign(q.data(), q.data() + kNumJoints);
  return msg;
}

Eigen::Vector3d fromRos(const geometry_msgs::Point& p) { return {p.x, p.y, p.z}; }
Eigen::Vector3d fromRos(const geometry_msgs::Vector3& v) { return {v.x, v.y, v.z}; }

Isometry fromRos(const geometry_msgs::Pose& pose) {
  Isometry T = Isometry::Identity();
  T.translation() = fromRos(pose.position);
  T.linear() = Eigen::Quaterniond(pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z)
                   .normalized()
                   .toRotationMatrix();
  return T;
}

geometry_msgs::Point toRosPoint(const Eigen::Vector3d& p) {
  geometry_msgs::Point msg;
  msg.x = p.x();
  msg.y = p.y();
  msg.z = p.z();
  return msg;
}

geometry_msgs::Vector3 toRosVector(const Eigen::Vector3d& v) {
  geometry_msgs::Vector3 msg;
  msg.x = v.x();
  msg.y = v.y();
  msg.z = v.z();
  return msg;
}

geometry_msgs::Pose toRos(const Isometry& T) {
  geometry_msgs::Pose msg;
  msg.position = toRosPoint(T.translation());
  const Eigen::Quaterniond q(T.rotation());
  msg.orientation.x = q.x();
  msg.orientation.y = q.y();
  msg.orientation.z = q.z();
  msg.orientation.w = q.w();
  return msg;
}

leaf_probe::Measurement toRos(const InstrumentReading& reading) {
  leaf_probe::Measurement msg;
  msg.header.stamp = ros::Time(reading.stamp_unix_s);
  msg.instrument = reading.instrument;
  msg.x_name = reading.x_name;
  msg.x_unit = reading.x_unit;
  msg.x = reading.x;
  msg.y_name = reading.y_name;
  msg.y_unit = reading.y_unit;
  msg.y = reading.y;
  for (const ReadingScalar& s : reading.scalars) {
    msg.scalar_names.push_back(s.name);
    msg.scalar_values.push_back(s.value);
    msg.scalar_units.push_back(s.unit);
  }
  msg.raw_file = reading.raw_file;
  return msg;
}

Result<InstrumentReading> fromRos(const leaf_probe::Measurement& msg) {
  if (msg.x.size() != msg.y.size()) {
    return Error{"malformed measurement: " + std::to_string(msg.x.size()) + " x values but " +
                     std::to_string(msg.y.size()) + " y values",
                 ErrorCode::kInvalidInput};
  }
  if (msg.scalar_names.size() != msg.scalar_values.size() || msg.scalar_names.size() != msg.scalar_units.size()) {
    return Error{"malformed measurement: " + std::to_string(msg.scalar_names.size()) + " scalar names, " +
                     std::to_string(msg.scalar_values.size()) + " values, " + std::to_string(msg.scalar_units.size()) +
                     " units",
                 ErrorCode::kInvalidInput};
  }
  auto finite = [](const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double d) { return std::isfinite(d); });
  };
  if (!finite(msg.x) || !finite(msg.y) || !finite(msg.scalar_values)) {
    return Error{"malformed measurement: a value is not finite", ErrorCode::kInvalidInput};
  }
  InstrumentReading r;
  r.stamp_unix_s = msg.header.stamp.toSec();
  r.instrument = msg.instrument;
  r.x_name = msg.x_name;
  r.x_unit = msg.x_unit;
  r.x = msg.x;
  r.y_name = msg.y_name;
  r.y_unit = msg.y_unit;
  r.y = msg.y;
  for (size_t i = 0; i < msg.scalar_names.size(); ++i) {
    r.scalars.push_back({msg.scalar_names[i], msg.scalar_values[i], msg.scalar_units[i]});
  }
  r.raw_file = msg.raw_file;
  return r;
}

Result<JointVector> jointsFromRos(const sensor_msgs::JointState& msg) {
  if (msg.name.size() != msg.position.size()) {
    return Error{"joint_states has " + std::to_string(msg.name.size()) + " names but " +
                 std::to_string(msg.position.size()) + " positions"};
  }
  JointVector q;
  for (int j = 0; j < kNumJoints; ++j) {
    bool found = false;
    for (size_t i = 0; i < msg.name.size(); ++i) {
      if (msg.name[i] != kJointNames[j]) continue;
      if (!std::isfinite(msg.position[i]))
        return Error{std::string("joint_states: ") + kJointNames[j] + " is not finite"};
      q[j] = msg.position[i];
      found = true;
    }
    if (!found) return Error{std::string("joint_states has no ") + kJointNames[j]};
  }
  return q;
}

}  // namespace leaf_probe
