// Profilometer sweep assembly (paper Eq. 1 and 2): scan lines in the scanner frame -> one cloud in base_link.
//
// Two ways to place line n:
//  - kSpeedProfile: the paper's model. The flange translates along a straight line with a trapezoidal speed
//    profile starting at T_base_flange_start when line 1 is taken; line n is taken at t = (n - 1) / f. Then
//    p_base = T_base_flange(t) * T_flange_scanner * q_scan, with T_base_flange(t) = Trans(s(t) * V_e) *
//    T_base_flange_start (Eq. 1 gives s(t); Eq. 2 the chain). Expressing V_e in the scanner frame as in the
//    paper gives the same point.
//  - kMeasuredPoses: each line's flange pose is interpolated (linear + slerp) from measured, stamped flange
//    poses (joint states through forward kinematics, or tf) at the line's stamp.
// Invalid points (+-Inf, NaN, outside the scanner's range) are dropped, the result is cropped to a box and
// regularised by a voxel grid (voxelGridSafe).
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"

namespace YAML {
class Node;
}

namespace leaf_probe {

/// One profilometer line in profilometer_optical_frame (metres); invalid pixels are NaN or +-Inf.
struct ScanProfile {
  /// Line counter of the sensor, 0-based (n - 1 in Eq. 1). Gaps mean missing lines.
  int64_t line_index = 0;
  /// Acquisition time, seconds (any epoch shared with the measured poses).
  double stamp_s = 0.0;
  std::vector<Eigen::Vector3f> points;
};

/// Straight sweep with a trapezoidal speed profile (paper Eq. 1).
struct SweepMotion {
  Isometry T_base_flange_start = Isometry::Identity();
  /// Direction of the flange translation in base_link (normalised internally).
  Eigen::Vector3d direction_base = Eigen::Vector3d::UnitX();
  double length_m = 0.3;
  double speed_mps = 0.1;
  double accel_mps2 = 0.5;
  double decel_mps2 = 0.5;
  /// The start configuration the line was checked from (its IK branch); a driver following the line in joint space
  /// continues on this branch rather than guessing it from measured joints near a wrist singularity.
  std::optional<JointVector> q_start;
};

struct StampedPose {
  double stamp_s = 0.0;
  Isometry T_base_flange = Isometry::Identity();
};

/// Axis-aligned box in base_link.
struct CropBox {
  Eigen::Vector3d min_m = Eigen::Vector3d::Constant(-1e9);
  Eigen::Vector3d max_m = Eigen::Vector3d::Constant(1e9);
  bool contains(const Eigen::Vector3f& p) const {
    return p.x() >= min_m.x() && p.y() >= min_m.y() && p.z() >= min_m.z() && p.x() <= max_m.x() && p.y() <= max_m.y() &&
           p.z() <= max_m.z();
  }
};

enum class SweepPlacement { kSpeedProfile, kMeasuredPoses };

struct SweepAssemblerConfig {
  /// The sensor's line rate. With `stamps: arrival` the rate the driver delivers is measured instead.
  double scan_rate_hz = 2000.0;
  /// "acquisition": a line's stamp is when it was taken (our simulated profilometer, drivers that pass the sensor's
  /// clock); "arrival": when it reached the driver (keyence_experimental's ros::Time::now()), re-timed from arrival
  /// order and the measured period before placing (perception/profile_input.h).
  std::string stamps = "acquisition";
  /// "speed_profile" (paper Eq. 1) or "measured_poses".
  std::string placement = "speed_profile";
  /// Valid depth window of the profilometer along its optical z (Keyence LJ-V7300: 0.155..0.445 m).
  double min_range_m = 0.155;
  double max_range_m = 0.445;
  double voxel_size_m = 0.001;
  /// A stamp gap larger than this many line periods is reported as missing lines.
  double max_gap_periods = 1.5;
  /// Lines this far outside the measured pose interval are dropped (measured_poses only).
  double max_pose_extrapolation_s = 0.005;
  /// Two consecutive placed lines whose scanner origins are farther apart than this leave the space between them
  /// unobserved: the sweep's coverage (AssembledSweep::covered) breaks there. At 0.1 m/s and 2 kHz lines are 0.05 mm
  /// apart; 2 mm is four lines of the sparsest driver the job accepts (0.5 mm spacing).
  double coverage_gap_m = 0.002;
  Isometry T_flange_scanner = Isometry::Identity();
  /// Profilometer time offset (start delay): a line stamped t (line index n) was taken at t + time_offset_s (Eq. 1:
  /// at n / f + time_offset_s after the motion started). Not read from perception.yaml: the profilometer calibration
  /// (config/calibration/profilometer.yaml, `time_offset_s`) sets it.
  double time_offset_s = 0.0;
};

Result<SweepAssemblerConfig> loadSweepAssemblerConfig(const YAML::Node& node, const std::string& file);

/// A run of placed lines with no gap wider than SweepAssemblerConfig::coverage_gap_m: the scanner origins (base_link)
/// of its first and last line. Between two runs, and beyond the ends, the sweep observed nothing.
struct CoveredStretch {
  Eigen::Vector3d from_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d to_m = Eigen::Vector3d::Zero();
};

struct AssembledSweep {
  /// base_link, voxelised; empty (with a warning) when no line had a valid point inside the crop: the lines still
  /// observed that space (`covered`), which is then free.
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud;
  std::vector<CoveredStretch> covered;  ///< where the placed lines were, in sweep order
  size_t lines_used = 0;
  size_t missing_lines = 0;  ///< lines the gaps in line indices (or stamps) say never arrived
  size_t raw_points = 0;     ///< valid points before crop and voxel grid
  std::vector<std::string> warnings;
};

/// Displacement s(t) along the sweep direction of the trapezoidal (or triangular, when the sweep is too short to
/// reach full speed) profile; 0 before the start, length_m after the end.
double sweepDisplacement(const SweepMotion& motion, double t_s);
/// Time from the start of the acceleration to standstill.
double sweepDuration(const SweepMotion& motion);

/// Interpolates the flange pose at `stamp_s` from poses sorted by stamp; fails outside [first, last] + tolerance.
Result<Isometry> interpolatePose(const std::vector<StampedPose>& poses, double stamp_s, double tolerance_s);

class SweepAssembler {
 public:
  explicit SweepAssembler(SweepAssemblerConfig config);

  /// Paper placement (Eq. 1 + 2).
  Result<AssembledSweep> assemble(const std::vector<ScanProfile>& profiles, const SweepMotion& motion,
                                  const CropBox& crop = CropBox()) const;
  /// Placement by measured flange poses interpolated at each profile's stamp.
  Result<AssembledSweep> assemble(const std::vector<ScanProfile>& profiles, const std::vector<StampedPose>& poses,
                                  const CropBox& crop = CropBox()) const;

  const SweepAssemblerConfig& config() const { return config_; }
  SweepPlacement placement() const;

 private:
  Status checkProfiles(const std::vector<ScanProfile>& profiles) const;
  Result<AssembledSweep> finish(pcl::PointCloud<pcl::PointXYZ>::Ptr raw, size_t lines, size_t missing,
                                std::vector<CoveredStretch> covered, std::vector<std::string> warnings) const;

  SweepAssemblerConfig config_;
};

}  // namespace leaf_probe
