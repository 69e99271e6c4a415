// Conversions between core types and ROS messages (the only place where both meet).
#pragma once

#include <geometry_msgs/Point.h>
#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Vector3.h>
#include <leaf_probe/JointConfiguration.h>
#include <leaf_probe/Measurement.h>
#include <sensor_msgs/JointState.h>

#include <Eigen/Core>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/probing/instrument_reading.h"

namespace leaf_probe {

/// Fails for a wrong joint count or non-finite values, naming what is wrong.
Result<JointVector> fromRos(const leaf_probe::JointConfiguration& msg);
leaf_probe::JointConfiguration toRos(const JointVector& q);
/// The six arm joints of a joint_states message, by name (any order, extra joints ignored); fails naming a missing
/// or non-finite joint, or names and positions of different lengths.
Result<JointVector> jointsFromRos(const sensor_msgs::JointState& msg);

Eigen::Vector3d fromRos(const geometry_msgs::Point& p);
Eigen::Vector3d fromRos(const geometry_msgs::Vector3& v);
Isometry fromRos(const geometry_msgs::Pose& pose);
geometry_msgs::Point toRosPoint(const Eigen::Vector3d& p);
geometry_msgs::Vector3 toRosVector(const Eigen::Vector3d& v);
geometry_msgs::Pose toRos(const Isometry& T);

/// An instrument's reading as leaf_probe/Measurement (header stamp = the reading's UTC time).
leaf_probe::Measurement toRos(const InstrumentReading& reading);
/// Fails, naming what is wrong, for x and y (or scalar names, values and units) of different lengths and for
/// non-finite values: an instrument's malformed answer.
Result<InstrumentReading> fromRos(const leaf_probe::Measurement& msg);

}  // namespace leaf_probe
