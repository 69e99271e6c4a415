// Kinect hand-eye calibration (paper "3D mapping"): a chessboard is detected in the Kinect's IR (intensity)
// image at several flange poses (OpenCV findChessboardCorners + cornerSubPix + solvePnP), and AX = XB is solved
// for X = T_flange_camera with cv::calibrateHandEye, method PARK (Park and Martin 1994). Residuals: how much the
// target's pose in base_link, T_base_flange_i * X * T_camera_target_i, scatters over the samples.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "leaf_probe/common/camera.h"
#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"

namespace leaf_probe {

/// A chessboard: inner corners at (i * square_m, j * square_m, 0), i < inner_cols, j < inner_rows; the square
/// diagonal outside corner (0, 0) is black and the printed side (+z) faces the camera. inner_cols + inner_rows must
/// be odd (that fixes the corner order).
struct ChessboardSpec {
  int inner_cols = 9;
  int inner_rows = 6;
  double square_m = 0.04;
};

struct TargetDetection {
  std::vector<cv::Point2f> corners;  ///< in the spec's order
  Isometry T_camera_target = Isometry::Identity();
  double reprojection_rms_px = 0.0;
};

/// Fails (saying so) when the board is not seen completely.
Result<TargetDetection> detectChessboard(const cv::Mat& image, const ChessboardSpec& spec,
                                         const PinholeIntrinsics& intrinsics);

struct HandEyeSample {
  Isometry T_base_flange = Isometry::Identity();
  Isometry T_camera_target = Isometry::Identity();
};

struct HandEyeConfig {
  int min_poses = 3;               ///< fewer is an error (AX = XB needs two motions with different axes)
  int recommended_poses = 8;       ///< fewer is a warning
  double min_rotation_deg = 15.0;  ///< largest relative rotation between two samples below this: warning
  double min_axis_spread = 0.2;    ///< second singular value of the relative rotation axes: below, a warning
  double min_conditioning = 0.05;  ///< handEyeConditioning below this: a warning (the translation is ill-posed)
};

struct HandEyeResult {
  Isometry T_flange_camera = Isometry::Identity();
  double residual_mm = 0.0;   ///< RMS distance of the target origins in base from their mean
  double residual_deg = 0.0;  ///< RMS angle of the target orientations in base from their mean
  int samples = 0;
  double max_rotation_deg = 0.0;
  double axis_spread = 0.0;
  double conditioning = 0.0;               ///< handEyeConditioning of the flange poses (calibration/handeye_views.h)
  std::vector<double> sample_residual_mm;  ///< per sample: its target origin in base from the mean
  std::vector<std::string> warnings;
};

Result<HandEyeResult> calibrateHandEyePark(const std::vector<HandEyeSample>& samples, const HandEyeConfig& config = {});

}  // namespace leaf_probe
