// Conversions between the job's planning and segmentation results and the prmce_planner / leaf_segmenter service
// messages. Every field crosses: fromRos(toRos(x)) == x (test/integration/service_conversions_itest.cpp).
#pragma once

#include <leaf_probe/PlanPath.h>
#include <leaf_probe/SegmentLeaves.h>

#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/planning/prmce_planner.h"

namespace leaf_probe {

/// A plan's result into the plan_path response (status, message, path, every figure and stage time).
void toRos(const PlanResult& result, leaf_probe::PlanPath::Response& response);
/// The response back into a PlanResult; a malformed response (unknown status, bad joint vector) is an error.
Result<PlanResult> fromRos(const leaf_probe::PlanPath::Response& response);

/// A segmentation into the segment_leaves response: the voxelised cloud, labels, segments (with their indices),
/// candidates (every field), timings, rejections, cloud figures, effective parameters, empty reason and warnings.
void toRos(const LeafSegmentation& segmentation, uint32_t plant_id, leaf_probe::SegmentLeaves::Response& response);
/// The response (success = true) back into the LeafSegmentation; inconsistent sizes are an error.
Result<LeafSegmentation> fromRos(const leaf_probe::SegmentLeaves::Response& response);

/// Points as a flat x, y, z array (float64: exactly the job's points) and back; a length not a multiple of 3 is an
/// error.
std::vector<double> toRosXyz(const std::vector<Eigen::Vector3d>& points);
Result<std::vector<Eigen::Vector3d>> fromRosXyz(const std::vector<double>& xyz);

}  // namespace leaf_probe
