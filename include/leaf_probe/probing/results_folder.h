// Reads back what a finished (or interrupted) job left in its results folder, for displays (results_viewer):
//   chamber_map.pcd           the fused Kinect map (x y z)
//   plant_<id>_scan.pcd       each plant's scan; its extents are the plant box drawn (the job does not write the
//                             k-means boxes; the scan reaches below the canopy, so the box does too)
//   plant_<id>_segments.pcd   the labelled cloud (x y z segment), probing/segmentation_export.h
//   candidates.csv            the probing candidates per plant
//   probe_attempts.csv        one row per attempt (probing/results_log.h)
// Nothing is required: a missing, unreadable or truncated file, or a bad row, is one warning naming the file (and
// the line), and the rest is read.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/perception/plant_clustering.h"
#include "leaf_probe/probing/results_log.h"

namespace leaf_probe {

struct ResultsFolderPlant {
  int id = 0;
  std::vector<Eigen::Vector3f> scan;    ///< plant_<id>_scan.pcd
  std::vector<Eigen::Vector3f> points;  ///< plant_<id>_segments.pcd
  std::vector<int> labels;              ///< per point of `points`: segment id, -1 rejected
  std::vector<ProbeTarget> candidates;  ///< candidates.csv rows of this plant, in file order
};

struct ResultsFolder {
  std::string dir;
  std::vector<Eigen::Vector3f> chamber_map;
  std::map<int, ResultsFolderPlant> plants;  ///< by plant id: every plant any file names
  std::vector<ProbeAttempt> attempts;
  std::vector<std::string> warnings;  ///< one per file or row that could not be read

  /// One box per plant with a scan (else its segmented points): the extents of its points.
  std::vector<PlantBox> plantBoxes() const;
};

/// Fails only when `dir` is not a folder; everything else is a warning.
Result<ResultsFolder> readResultsFolder(const std::string& dir);

/// probe_attempts.csv row by row: the rows ResultsLog::readCsv accepts; every other row (cut short, malformed)
/// is a warning with its line number, and the rows after it are still read.
std::vector<ProbeAttempt> readAttemptsLenient(const std::string& path, std::vector<std::string>& warnings);

}  // namespace leaf_probe
