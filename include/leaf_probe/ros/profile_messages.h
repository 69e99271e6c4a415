// A profilometer line from a sensor_msgs/PointCloud2 as any driver publishes it: the fields' offsets and datatypes
// (float32 or float64), point_step with padding (PCL's 16-byte PointXYZ), row_step, height 1 or N, either byte
// order. Points with a NaN or infinite coordinate (REP-117 out-of-range) are counted and dropped.
#pragma once

#include <sensor_msgs/PointCloud2.h>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/profile_input.h"

namespace leaf_probe {

/// The message's x/y/z layout; an error names a missing field or an unsupported datatype.
Result<PointBufferLayout> profileLayout(const sensor_msgs::PointCloud2& msg);

/// The valid points of `msg` (profileLayout + decodeProfilePoints).
Result<DecodedProfile> decodeProfile(const sensor_msgs::PointCloud2& msg);

}  // namespace leaf_probe
