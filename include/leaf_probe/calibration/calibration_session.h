// Calibration session folders: what a guided routine recorded, per sample, so that the same folder can be solved
// again offline. One folder per calibration:
//   tcp:          tcp_poses.yaml              tcp_session: {poses: [{xyz_m, quaternion_xyzw}, ...]}
//   hand-eye:     handeye_samples.yaml        handeye_session: {target: {inner_cols, inner_rows, square_m},
//                                               intrinsics: {width_px, height_px, fx, fy, cx, cy},
//                                               samples: [{image, xyz_m, quaternion_xyzw}, ...]}
//                 + the IR images (8-bit PNG) the samples name
//   profilometer: profilometer_samples.yaml   profilometer_session: {initial: {xyz_m, quaternion_xyzw},
//                                               lines: [{plate, xyz_m, quaternion_xyzw}, ...]}
//                 + profilometer_points.csv   line,x_m,z_m   (valid points per line, profilometer_optical_frame)
//                 optional, for the time offset (calibration/profilometer_time_offset.h): `sweeps: [{plate}, ...]`
//                 in the yaml + profilometer_sweep_lines.csv  sweep,stamp_s,x_m,z_m (points of the moving lines)
//                 + profilometer_sweep_poses.csv  sweep,stamp_s,x_m,y_m,z_m,qx,qy,qz,qw (reported flange poses)
// Poses are the flange in base_link as the robot reported them. Readers are strict and name what is missing.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "leaf_probe/calibration/calibration_files.h"
#include "leaf_probe/calibration/handeye_calibration.h"
#include "leaf_probe/calibration/profilometer_calibration.h"
#include "leaf_probe/calibration/profilometer_time_offset.h"
#include "leaf_probe/calibration/tcp_calibration.h"
#include "leaf_probe/common/camera.h"

namespace leaf_probe {

constexpr const char* kTcpSessionFile = "tcp_poses.yaml";
constexpr const char* kHandEyeSessionFile = "handeye_samples.yaml";
constexpr const char* kProfilometerSessionFile = "profilometer_samples.yaml";
constexpr const char* kProfilometerPointsFile = "profilometer_points.csv";
constexpr const char* kProfilometerSweepLinesFile = "profilometer_sweep_lines.csv";
constexpr const char* kProfilometerSweepPosesFile = "profilometer_sweep_poses.csv";

struct HandEyeSession {
  ChessboardSpec target;
  PinholeIntrinsics intrinsics;
  std::vector<Isometry> T_base_flange;
  std::vector<std::string> images;  ///< file names inside the session folder
};

struct ProfilometerSession {
  Isometry initial_T_flange_scanner = Isometry::Identity();  ///< the CAD guess
  std::vector<PlateObservation> plates;
  std::vector<CalibrationSweep> sweeps;  ///< moving sweeps for the time offset (none: not calibrated)
};

Status writeTcpSession(const std::string& dir, const std::vector<Isometry>& T_base_flange);
Result<std::vector<Isometry>> readTcpSession(const std::string& dir);
/// Writes the yaml; the images must be written by the caller (cv::imwrite) under the names given.
Status writeHandEyeSession(const std::string& dir, const HandEyeSession& session);
Result<HandEyeSession> readHandEyeSession(const std::string& dir);
Status writeProfilometerSession(const std::string& dir, const ProfilometerSession& session);
Result<ProfilometerSession> readProfilometerSession(const std::string& dir);

// Solving a session folder into a calibration file (what the calibrate_* tools do).
struct TcpSolution {
  TcpCalibrationResult result;
  TcpCalibrationFile file;
};
struct HandEyeSolution {
  HandEyeResult result;
  MountCalibrationFile file;
  int images = 0, detected = 0;
  std::vector<std::string> missed;  ///< images without the target
  /// Views with the target found but left out: a reprojection RMS above max(3 x the median, 0.3 px), or the
  /// target's pose in base more than max(3 x the median, 1 mm) from the others' after a first solve (re-solved).
  std::vector<std::string> rejected;
  std::vector<double> view_reprojection_px;  ///< per image used
  double reprojection_rms_px = 0.0;
};
struct ProfilometerSolution {
  ProfilometerCalibrationResult result;
  std::optional<TimeOffsetResult> time_offset;  ///< when the session has sweeps
  MountCalibrationFile file;
};

Result<TcpSolution> solveTcpSession(const std::string& dir);
Result<HandEyeSolution> solveHandEyeSession(const std::string& dir);
Result<ProfilometerSolution> solveProfilometerSession(const std::string& dir);

}  // namespace leaf_probe
