// Plain marker data (probing/job_markers.h) to visualization_msgs: the one place where both meet.
#pragma once

#include <std_msgs/ColorRGBA.h>
#include <visualization_msgs/MarkerArray.h>

#include <string>
#include <vector>

#include "leaf_probe/probing/job_markers.h"

namespace leaf_probe {

std_msgs::ColorRGBA toRos(const Rgba& colour);
visualization_msgs::Marker toRos(const MarkerData& marker, const std::string& frame_id, const ros::Time& stamp);
/// A DELETEALL first, then every marker: the display shows exactly `markers` (latched topics replace the picture).
visualization_msgs::MarkerArray toRos(const std::vector<MarkerData>& markers, const std::string& frame_id,
                                      const ros::Time& stamp);

}  // namespace leaf_probe
