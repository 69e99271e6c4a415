// The calibration results the pipeline believes (config/calibration/*.yaml), written by the calibration tools and
// read by the job and the launch files:
//   tcp.yaml             tcp: {tip_in_flange_m, standard_error_mm, residual_rms_mm, poses, source}
//   kinect_handeye.yaml  kinect_handeye: {parent, child, xyz_m, quaternion_xyzw, residual_mm, residual_deg,
//                                          samples, method, source}
//   profilometer.yaml    profilometer: {parent, child, xyz_m, quaternion_xyzw, rms_mm, iterations, planes,
//                                       lines, points, [time_offset_s, time_offset_se_s, sweeps], source}
// Strict: unknown keys are errors, xyz_m / quaternion_xyzw / tip_in_flange_m are required; the quaternion must be
// unit length (1e-6).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/robot/urdf_frames.h"

namespace leaf_probe {

struct TcpCalibrationFile {
  Eigen::Vector3d tip_in_flange_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d standard_error_mm = Eigen::Vector3d::Zero();  ///< paper Table 1
  double residual_rms_mm = 0.0;
  int poses = 0;
  std::string source;
};

struct MountCalibrationFile {
  std::string parent = "flange";
  std::string child;
  Isometry T_parent_child = Isometry::Identity();
  // Quality figures (what the solver reported).
  double residual_mm = 0.0;   ///< hand-eye: spread of the target in base; profilometer: final RMS point-to-plane
  double residual_deg = 0.0;  ///< hand-eye only
  int samples = 0;            ///< poses (hand-eye) or lines (profilometer)
  int iterations = 0;         ///< profilometer only
  int planes = 0;             ///< profilometer only
  int points = 0;             ///< profilometer only
  /// Profilometer only: line stamps + this = when the line was taken, on the joint states' clock (absent: 0, not
  /// calibrated); its standard error and the sweeps it came from.
  std::optional<double> time_offset_s;
  double time_offset_se_s = 0.0;
  int sweeps = 0;
  std::string method;
  std::string source;
};

constexpr const char* kTcpCalibrationFile = "tcp.yaml";
constexpr const char* kKinectCalibrationFile = "kinect_handeye.yaml";
constexpr const char* kProfilometerCalibrationFile = "profilometer.yaml";

Result<TcpCalibrationFile> loadTcpCalibration(const std::string& path);
/// `section`: "kinect_handeye" or "profilometer".
Result<MountCalibrationFile> loadMountCalibration(const std::string& path, const std::string& section);
Status writeTcpCalibration(const TcpCalibrationFile& c, const std::string& path);
Status writeMountCalibration(const MountCalibrationFile& c, const std::string& section, const std::string& path);

/// Reads {xyz_m, quaternion_xyzw} (both required, finite, a unit quaternion) through `r`; errors name the key.
Isometry readXyzQuaternionPose(YamlReader& r);

/// The frames the pipeline uses: the URDF's CAD values overridden by the three files in `dir`; `used` lists the
/// files read. Errors name a missing or malformed file. A result far (> 20 mm or > 5 deg) from the CAD value is a
/// warning with the numbers, in `warnings`.
Result<SensingUnitFrames> applyCalibration(const SensingUnitFrames& cad, const std::string& dir,
                                           std::vector<std::string>* used = nullptr,
                                           std::vector<std::string>* warnings = nullptr);

/// The profilometer's calibrated time offset in `dir`/profilometer.yaml (0 when the file has none, or dir is "cad");
/// errors name a malformed file.
Result<double> profilometerTimeOffset(const std::string& dir);

/// The URDF with the origins of the fixed joints to kinect2_ir_optical_frame, profilometer_optical_frame and
/// probe_tip replaced by `frames` (so robot_state_publisher's tf carries the calibration). Checked by parsing the
/// result back; errors name a joint that is missing.
Result<std::string> urdfWithCalibration(const std::string& urdf_xml, const SensingUnitFrames& frames);

/// How far a calibration result is from the CAD guess, as a warning ("" when within 20 mm and 5 deg).
std::string farFromCadWarning(const std::string& what, const Isometry& result, const Isometry& cad);

}  // namespace leaf_probe
