// What a probing job needs from leaf segmentation, behind one small interface beside ChamberHardware: a plant cloud
// in, the whole LeafSegmentation out (voxelised cloud, labels, segments, every candidate field, timings, figures,
// rejections, warnings). Two implementations:
//  - InProcessLeafSegmentation (here): the LeafSegmenter of this process (probe_job, scripts/demo, tests);
//  - RosLeafSegmentation (ros/ros_leaf_segmentation.h): the leaf_segmenter node's segment_leaves service.
#pragma once

#include <cstdint>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/leaf_segmenter.h"

namespace leaf_probe {

class LeafSegmentationProvider {
 public:
  virtual ~LeafSegmentationProvider() = default;

  /// Segments one plant's cloud (base_link); `plant_id` only names the plant in messages. Fails with a message
  /// saying what is wrong (bad cloud, or the segmenter cannot be reached).
  virtual Result<LeafSegmentation> segment(const pcl::PointCloud<pcl::PointXYZ>& cloud, uint32_t plant_id) = 0;
};

/// The LeafSegmenter of this process (same results as calling it directly).
class InProcessLeafSegmentation : public LeafSegmentationProvider {
 public:
  explicit InProcessLeafSegmentation(const LeafSegmenter& segmenter) : segmenter_(segmenter) {}

  Result<LeafSegmentation> segment(const pcl::PointCloud<pcl::PointXYZ>& cloud, uint32_t /*plant_id*/) override {
    return segmenter_.segment(cloud);
  }

 private:
  const LeafSegmenter& segmenter_;
};

}  // namespace leaf_probe
