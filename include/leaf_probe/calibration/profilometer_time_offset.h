// Profilometer time offset (start delay) calibration: how late the profilometer's line stamps are against the
// robot's joint-state stamps. A line stamped t was taken when the flange was at T_base_flange(t + time_offset_s).
//
// Data: sweeps of flat plates with the arm moving (as the job sweeps), each plate swept in both directions along a
// line that is not parallel to it (the scanner moves towards or away from the plate while it crosses it). Per line
// the stamp and its valid points (profilometer_optical_frame), per sweep the flange poses the robot reported with
// their stamps (joint states through forward kinematics). Nothing but recorded sensor data and measured joints.
//
// Method: for a trial offset dt every line is placed at the flange pose interpolated (linear + slerp) at its stamp
// + dt with the calibrated mount; the points of all sweeps of one plate are fitted by one plane (PCA, inliers). A
// wrong dt moves the points of the two directions apart along the sweep, which, the sweep crossing the plate,
// shows as two parallel planes: the summed squared point-to-plane distance is smallest at the true offset. A coarse
// scan over [-max_abs_s, max_abs_s] finds the basin, a golden-section search refines it; the standard error comes
// from the curvature of the cost (point-to-plane noise over the information about dt). Offsets the sweeps do not
// observe (all sweeps parallel to their plates, one direction only at constant speed) are errors.
#pragma once

#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"

namespace leaf_probe {

struct TimedProfileLine {
  double stamp_s = 0.0;                 ///< as the profilometer driver stamped it
  std::vector<Eigen::Vector3d> points;  ///< valid points, profilometer_optical_frame
};

struct StampedFlangePose {
  double stamp_s = 0.0;
  Isometry T_base_flange = Isometry::Identity();  ///< reported (forward kinematics of the reported joints)
};

/// One sweep over one plate pose.
struct CalibrationSweep {
  int plate = 0;
  std::vector<TimedProfileLine> lines;
  std::vector<StampedFlangePose> poses;  ///< sorted by stamp
};

struct TimeOffsetConfig {
  double max_abs_s = 0.05;             ///< the offset is searched within +- this
  double coarse_step_s = 0.001;        ///< coarse scan step
  double tolerance_s = 1e-7;           ///< golden-section stop
  double inlier_m = 0.003;             ///< points farther than this from their plate's plane are not used
  int min_points = 1000;               ///< over all sweeps
  double max_standard_error_s = 5e-4;  ///< above: the offset is not observed by these sweeps
};

struct TimeOffsetResult {
  double time_offset_s = 0.0;
  double standard_error_s = 0.0;
  double rms_zero_m = 0.0;  ///< RMS point-to-plane with no offset
  double rms_m = 0.0;       ///< at the result
  int sweeps = 0, plates = 0, lines = 0, points = 0;
  int evaluations = 0;
  std::vector<std::string> warnings;
};

/// Interpolated flange pose at `stamp_s` (linear + slerp); false outside [first, last].
bool interpolateFlangePose(const std::vector<StampedFlangePose>& poses, double stamp_s, Isometry* out);

Result<TimeOffsetResult> calibrateProfilometerTimeOffset(const std::vector<CalibrationSweep>& sweeps,
                                                         const Isometry& T_flange_scanner,
                                                         const TimeOffsetConfig& config = {});

}  // namespace leaf_probe
