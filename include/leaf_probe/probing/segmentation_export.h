// The leaf segmentation of every plant, written into the results folder so a report can draw the paper's Figure 10
// (segments in distinct colours, rejected points, probing candidates with their normals) without re-running
// anything:
//   plant_<id>_segments.pcd   the voxelised cloud the segmentation worked on, fields x y z segment (int32; -1 for
//                             points rejected by region growing or the size and position filters), binary PCD
//   segments.csv              plant,segment,points,area_m2,centroid_{x,y,z}_m: one row per leaf segment
//   candidates.csv            plant,segment,candidate,{x,y,z}_m,normal_{x,y,z},rms_m,supervoxel_points: one row per
//                             probing candidate; `candidate` is the index the probe attempts log uses
// The files describe the segmentation of the latest run (a resumed job rewrites them).
#pragma once

#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/leaf_segmenter.h"

namespace leaf_probe {

struct PlantSegmentation {
  int plant_id = 0;
  const LeafSegmentation* segmentation = nullptr;
};

/// Writes the three kinds of files above into `dir` (which must exist). Fails with the file that could not be
/// written.
Status writeLeafSegmentations(const std::string& dir, const std::vector<PlantSegmentation>& plants);

/// Writes one labelled cloud as a binary PCD with fields x y z segment (exposed for tests).
Status writeSegmentCloud(const std::string& path, const LeafSegmentation& segmentation);

}  // namespace leaf_probe
