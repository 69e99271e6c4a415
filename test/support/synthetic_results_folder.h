// A small results folder of known content, written with the job's own writers (ResultsLog, segmentation export,
// PCL's PCD writer), for the results_viewer and results-folder tests:
//   plant 0: scan of 40 points in [0.70, 1.00] x [-0.60, -0.30] x [-0.30, -0.10], segments 0, 1, 2 of 10 points
//            each and 5 rejected points, 2 candidates per segment (candidates 0..5);
//   plant 1: scan of 20 points in [0.70, 1.00] x [0.10, 0.40] x [-0.25, -0.05], segment 0 of 10 points, 2
//            candidates;
//   attempts: (0,0,0) probed, (0,1,2) unreachable, (0,2,4) skipped, (1,0,0) no_path, (1,0,1) probed;
//   chamber_map.pcd: 100 points.
#pragma once

#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <filesystem>
#include <random>
#include <string>

#include "leaf_probe/common/result.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/probing/results_log.h"
#include "leaf_probe/probing/segmentation_export.h"

namespace leaf_probe::test {

struct SyntheticResults {
  static constexpr int kPlants = 2;
  static constexpr int kCandidates = 8;
  static constexpr int kAttempts = 5;
  static constexpr int kProbed = 2;
  static constexpr int kMapPoints = 100;
  static constexpr int kScanPoints[kPlants] = {40, 20};
  static constexpr int kSegmentPoints[kPlants] = {35, 10};  ///< labelled cloud sizes (plant 0: 5 rejected)
};

inline pcl::PointCloud<pcl::PointXYZ> uniformBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int n,
                                                 std::mt19937& rng) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    // The first two points are the corners, so the extents are known exactly.
    Eigen::Vector3d p = i == 0 ? lo
                        : i == 1
                            ? hi
                            : Eigen::Vector3d(lo + (hi - lo).cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng))));
    cloud.push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
  }
  return cloud;
}

inline JointVector syntheticGoal(double wrist) {
  JointVector q;
  q << 3.14, -1.9, 1.8, -1.5, -1.57, wrist;
  return q;
}

/// Writes the folder described above into `dir` (created; must not hold a probe_attempts.csv yet).
inline Status writeSyntheticResults(const std::string& dir) {
  std::filesystem::create_directories(dir);
  std::mt19937 rng(7);
  const Eigen::Vector3d lo[2] = {{0.70, -0.60, -0.30}, {0.70, 0.10, -0.25}};
  const Eigen::Vector3d hi[2] = {{1.00, -0.30, -0.10}, {1.00, 0.40, -0.05}};
  LeafSegmentation seg[2];
  for (int p = 0; p < 2; ++p) {
    const auto scan = uniformBox(lo[p], hi[p], SyntheticResults::kScanPoints[p], rng);
    if (pcl::io::savePCDFileBinary(dir + "/plant_" + std::to_string(p) + "_scan.pcd", scan) != 0) {
      return Error{"cannot write the scan of plant " + std::to_string(p)};
    }
    const int segments = p == 0 ? 3 : 1;
    seg[p].cloud.reset(new pcl::PointCloud<pcl::PointXYZ>);
    for (int s = 0; s < segments; ++s) {
      for (int i = 0; i < 10; ++i) {
        seg[p].cloud->push_back(pcl::PointXYZ(0.8f + 0.01f * i, static_cast<float>(lo[p].y() + 0.05 * (s + 1)), -0.2f));
        seg[p].labels.push_back(s);
      }
      LeafSegmentInfo info;
      info.id = static_cast<uint32_t>(s);
      info.points = 10;
      seg[p].segments.push_back(info);
      for (int c = 0; c < 2; ++c) {
        ProbeTarget t;
        t.segment = static_cast<uint32_t>(s);
        t.position = Eigen::Vector3d(0.8 + 0.02 * c, lo[p].y() + 0.05 * (s + 1), -0.2);
        t.normal = Eigen::Vector3d(0.0, 0.1 * c, 1.0).normalized();
        t.rms_m = 0.0005;
        seg[p].candidates.push_back(t);
      }
    }
    if (p == 0) {
      for (int i = 0; i < 5; ++i) {
        seg[p].cloud->push_back(pcl::PointXYZ(0.75f, -0.35f, -0.25f + 0.01f * i));
        seg[p].labels.push_back(-1);
      }
    }
  }
  if (auto status = writeLeafSegmentations(dir, {{0, &seg[0]}, {1, &seg[1]}}); !status) return status;
  const auto map = uniformBox({0.4, -0.9, -0.5}, {1.3, 0.9, 0.6}, SyntheticResults::kMapPoints, rng);
  if (pcl::io::savePCDFileBinary(dir + "/chamber_map.pcd", map) != 0) return Error{"cannot write chamber_map.pcd"};

  auto log = ResultsLog::open(dir, false);
  if (!log) return Error{log.error()};
  auto row = [&](int plant, int segment, int candidate, ProbeOutcome outcome, bool goal) {
    ProbeAttempt a;
    a.plant_id = plant;
    a.segment_id = segment;
    a.candidate_id = candidate;
    a.target_m = seg[plant].candidates[candidate].position;
    a.normal = seg[plant].candidates[candidate].normal;
    a.outcome = outcome;
    a.reason = std::string("synthetic, ") + toString(outcome);
    if (goal) a.joint_goal = syntheticGoal(0.1 * candidate);
    return log->append(a);
  };
  for (Status s : {row(0, 0, 0, ProbeOutcome::kProbed, true), row(0, 1, 2, ProbeOutcome::kUnreachable, false),
                   row(0, 2, 4, ProbeOutcome::kSkipped, false), row(1, 0, 0, ProbeOutcome::kNoPath, true),
                   row(1, 0, 1, ProbeOutcome::kProbed, true)}) {
    if (!s) return s;
  }
  return Status::Ok();
}

}  // namespace leaf_probe::test
