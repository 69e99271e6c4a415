// What a probing job needs from leaf segmentation, behind one small interface beside ChamberHardware: a plant cloud
// in, the whole LeafSegmentation out (voxelised cloud, labels, segments, every candidate field, timings, figures,
// rejections, warnings). Two implementations:
//  - InProcessLeafSegmentation (here): the LeafSegmenter of this process (probe_job, scripts/demo, tests);
//  - RosLeafSegmentation (ros/ros_leaf_segmentation.h): the leaf_segmenter node's segment_leaves service;
// and WithSpotTester, around another process's, for the spot tests of revisit days.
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

/// Another process's segmentation (the leaf_segmenter node's) with the spot tester its answer cannot carry, rebuilt
/// here by this process's segmenter (LeafSegmenter::spotTesterFor): a revisit day tests spots around last time's on
/// it as in process. One that cannot be rebuilt (the node runs another configuration) is said in the segmentation's
/// warnings, and the segmenter's own candidates are used.
class WithSpotTester : public LeafSegmentationProvider {
 public:
  WithSpotTester(LeafSegmentationProvider& inner, const LeafSegmenter& segmenter)
      : inner_(inner), segmenter_(segmenter) {}

  Result<LeafSegmentation> segment(const pcl::PointCloud<pcl::PointXYZ>& cloud, uint32_t plant_id) override {
    auto segmentation = inner_.segment(cloud, plant_id);
    if (!segmentation || segmentation->spot_tester || segmentation->segments.empty()) return segmentation;
    auto tester = segmenter_.spotTesterFor(*segmentation);
    if (tester) {
      segmentation->spot_tester = *tester;
    } else {
      segmentation->warnings.push_back("no spot tests around last time's spots on this plant: " + tester.error());
    }
    return segmentation;
  }

 private:
  LeafSegmentationProvider& inner_;
  const LeafSegmenter& segmenter_;
};

}  // namespace leaf_probe
