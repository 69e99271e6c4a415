// What an extra profilometer sweep would add (issue 24 item 2, docs/perception.md "Extra views"): the top passes
// leave parts of a plant unseen: leaves below the profilometer's depth window under a tall canopy, leaves under
// leaves. The Kinect map often still holds points there, coarse but enough to say that something is there. This
// model holds, on a voxel grid, what is known to be occupied (the map and the scan) and which map voxels no scan
// point explains yet (targets), and predicts for a candidate sweep how many targets its lines would see first:
// rays cast through the fan of the line, inside the depth window, stopped by the first occupied voxel.
//
// The sensor is the pipeline's own model of the profilometer (config: its range and line widths from the data
// sheet), never the simulator's.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

namespace leaf_probe {

/// The profilometer's field of view: a fan in the scanner's x-z plane (z = optical axis, x = along the line).
struct ProfilometerFan {
  double min_range_m = 0.155;  ///< Keyence LJ-V7300 (paper): 0.155..0.445 m
  double max_range_m = 0.445;
  double near_width_m = 0.110;  ///< line width at min_range_m
  double far_width_m = 0.240;   ///< ... and at max_range_m
};

/// One straight sweep: the scanner pose at its start, moved along `direction` by `length_m`.
struct CandidateSweep {
  Eigen::Isometry3d T_base_scanner = Eigen::Isometry3d::Identity();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();
  double length_m = 0.0;
  std::string kind;  ///< for the log: "tilted +35 deg over pass 2", "lowered 0.08 m over pass 1"
};

class ViewGainModel {
 public:
  /// `voxel_m`: the grid (about the Kinect map's point spacing); `explain_radius_m`: a map point with a scan point
  /// this close is explained (job.fusion_radius_m, the same rule by which fusion replaces map points).
  ViewGainModel(double voxel_m, double explain_radius_m, ProfilometerFan fan);

  /// Occupied voxels (they stop rays): the map around the plant and the scan.
  void addOccupied(const std::vector<Eigen::Vector3d>& points);
  /// Map points inside the region of interest become targets unless a scan point (markSeen) explains them.
  void addTargets(const std::vector<Eigen::Vector3d>& map_points, const Eigen::Vector3d& region_min,
                  const Eigen::Vector3d& region_max);
  /// New scan points: occupied, and the targets they explain are no longer targets.
  void markSeen(const std::vector<Eigen::Vector3d>& scan_points);
  /// Space no sensor has seen (the profilometer's shadows the Kinect did not see through either: ObservedSpace):
  /// a ray that reaches such a voxel first sees it, finding a leaf hidden there or showing it free. Replaces the
  /// previous set. Leaves under leaves are in neither map, so without this no view is predicted to find them.
  void setUnknown(const std::vector<Eigen::Vector3d>& points);

  /// Distinct target or unknown voxels the sweep's rays reach first (inside the depth window), sampling a line every
  /// `line_step_m` along the sweep and `rays_per_line` rays across the fan.
  size_t predictedTargets(const CandidateSweep& sweep, double line_step_m = 0.01, int rays_per_line = 24) const;
  size_t targets() const { return targets_.size(); }
  size_t unknown() const { return unknown_.size(); }
  double voxelArea() const { return voxel_m_ * voxel_m_; }

 private:
  using Key = int64_t;
  Eigen::Vector3i cellOf(const Eigen::Vector3d& p) const;
  static Key keyOf(const Eigen::Vector3i& c);

  double voxel_m_;
  double explain_radius_m_;
  ProfilometerFan fan_;
  std::unordered_set<Key> occupied_;
  std::unordered_set<Key> unknown_;
  /// Target voxel -> the map points in it (a target is explained when every one of them is).
  std::unordered_map<Key, std::vector<Eigen::Vector3d>> targets_;
};

}  // namespace leaf_probe
