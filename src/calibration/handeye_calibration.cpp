#include "leaf_probe/calibration/handeye_calibration.h"

#include "leaf_probe/calibration/handeye_views.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

namespace leaf_probe {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

cv::Mat cameraMatrix(const PinholeIntrinsics& k) {
  return (cv::Mat_<double>(3, 3) << k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0);
}

Eigen::Matrix3d meanRotation(const std::vector<Eigen::Matrix3d>& rotations) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const auto& R : rotations) sum += R;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace

Result<TargetDetection> detectChessboard(const cv::Mat& image, const ChessboardSpec& spec,
                                         const PinholeIntrinsics& intrinsics) {
  if (image.empty() || image.type() != CV_8UC1) return Error{"target detection needs an 8-bit grey image"};
  if ((spec.inner_cols + spec.inner_rows) % 2 == 0) {
    return Error{"chessboard: inner_cols + inner_rows must be odd, or the corner order is ambiguous"};
  }
  const cv::Size pattern(spec.inner_cols, spec.inner_rows);
  std::vector<cv::Point2f> corners;
  if (!cv::findChessboardCorners(
          image, pattern, corners,
          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK)) {
    return Error{"no chessboard (" + std::to_string(spec.inner_cols) + "x" + std::to_string(spec.inner_rows) +
                 " inner corners) seen in the image"};
  }
  // The refinement window: a little under half the smallest corner spacing in the image (a window reaching the
  // next corner pulls the estimate), 2..8 px half-width.
  double spacing = 1e9;
  for (int j = 0; j < spec.inner_rows; ++j) {
    for (int i = 0; i < spec.inner_cols; ++i) {
      const cv::Point2f& p = corners[j * spec.inner_cols + i];
      if (i + 1 < spec.inner_cols)
        spacing = std::min(spacing, double(cv::norm(corners[j * spec.inner_cols + i + 1] - p)));
      if (j + 1 < spec.inner_rows)
        spacing = std::min(spacing, double(cv::norm(corners[(j + 1) * spec.inner_cols + i] - p)));
    }
  }
  const int half = std::clamp(static_cast<int>(0.4 * spacing), 2, 8);
  cv::cornerSubPix(image, corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
  // The square diagonally outside corner (0, 0) is black; OpenCV may start from the opposite end.
  auto intensity = [&](const cv::Point2f& p) {
    const int u = std::clamp(static_cast<int>(std::lround(p.x)), 0, image.cols - 1);
    const int v = std::clamp(static_cast<int>(std::lround(p.y)), 0, image.rows - 1);
    return static_cast<int>(image.at<uint8_t>(v, u));
  };
  // OpenCV may start at any corner of the grid and run either way. Corner (0, 0) is the one whose inside square
  // (towards corner (1, 1)) is black and from which the rows (x) and columns (y) turn clockwise in the image: the
  // printed side is the target's +z, which faces the camera.
  const int cols = spec.inner_cols, rows = spec.inner_rows;
  bool ordered = false;
  for (int flip = 0; flip < 4 && !ordered; ++flip) {
    std::vector<cv::Point2f> c(corners.size());
    for (int j = 0; j < rows; ++j) {
      for (int i = 0; i < cols; ++i) {
        const int si = (flip & 1) ? cols - 1 - i : i, sj = (flip & 2) ? rows - 1 - j : j;
        c[j * cols + i] = corners[sj * cols + si];
      }
    }
    const cv::Point2f dx = c[1] - c[0], dy = c[cols] - c[0];
    const bool clockwise = dx.x * dy.y - dx.y * dy.x < 0.0f;
    const bool dark = intensity(c[0] + 0.5f * dx + 0.5f * dy) < intensity(c[0] + 1.5f * dx + 0.5f * dy);
    if (clockwise && dark) {
      corners = c;
      ordered = true;
    }
  }
  if (!ordered) return Error{"chessboard: cannot tell the corner order (no corner has the black inner square)"};
  std::vector<cv::Point3f> object;
  for (int j = 0; j < spec.inner_rows; ++j) {
    for (int i = 0; i < spec.inner_cols; ++i) {
      object.emplace_back(static_cast<float>(i * spec.square_m), static_cast<float>(j * spec.square_m), 0.0f);
    }
  }
  const cv::Mat K = cameraMatrix(intrinsics);
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(object, corners, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_ITERATIVE)) {
    return Error{"chessboard: solvePnP failed"};
  }
  std::vector<cv::Point2f> projected;
  cv::projectPoints(object, rvec, tvec, K, cv::noArray(), projected);
  double sum = 0.0;
  for (size_t i = 0; i < corners.size(); ++i) {
    const cv::Point2f d = projected[i] - corners[i];
    sum += d.dot(d);
  }
  TargetDetection det;
  det.corners = corners;
  det.reprojection_rms_px = std::sqrt(sum / corners.size());
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(tvec, te);
  det.T_camera_target.linear() = Re;
  det.T_camera_target.translation() = te;
  return det;
}

namespace {

/// How much the poses can tell: the largest rotation between two of them, the spread of the relative rotations' axes
/// (all about one axis is degenerate) and the conditioning of the set.
void measurePoseDiversity(const std::vector<HandEyeSample>& samples, HandEyeResult& result) {
  const int n = static_cast<int>(samples.size());
  std::vector<Eigen::Vector3d> axes;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const Eigen::AngleAxisd rel(samples[i].T_base_flange.linear().transpose() * samples[j].T_base_flange.linear());
      result.max_rotation_deg = std::max(result.max_rotation_deg, rel.angle() * kRadToDeg);
      if (rel.angle() > 1e-3) axes.push_back(rel.axis());
    }
  }
  if (axes.size() >= 2) {
    Eigen::MatrixXd A(axes.size(), 3);
    for (size_t i = 0; i < axes.size(); ++i) A.row(i) = axes[i].transpose();
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
    result.axis_spread = svd.singularValues()(1) / std::sqrt(static_cast<double>(axes.size()));
  }
  std::vector<Isometry> flanges;
  for (const HandEyeSample& s : samples) flanges.push_back(s.T_base_flange);
  result.conditioning = handEyeConditioning(flanges);
}

/// Warnings for a set that solves but says little: few poses, small rotations, one axis, poor conditioning.
void warnAboutPoses(int n, const HandEyeConfig& config, HandEyeResult& result) {
  char buf[200];
  if (n < config.recommended_poses) {
    std::snprintf(buf, sizeof(buf), "only %d poses (%d or more recommended)", n, config.recommended_poses);
    result.warnings.emplace_back(buf);
  }
  if (result.max_rotation_deg < config.min_rotation_deg) {
    std::snprintf(buf, sizeof(buf), "degenerate poses: the largest rotation between two poses is %.1f deg (< %.1f)",
                  result.max_rotation_deg, config.min_rotation_deg);
    result.warnings.emplace_back(buf);
  }
  if (result.axis_spread < config.min_axis_spread) {
    std::snprintf(buf, sizeof(buf), "degenerate poses: the rotations are (nearly) about one axis (spread %.3f < %.3f)",
                  result.axis_spread, config.min_axis_spread);
    result.warnings.emplace_back(buf);
  }
  if (result.conditioning < config.min_conditioning) {
    std::snprintf(buf, sizeof(buf),
                  "poorly conditioned poses: conditioning %.3f < %.3f (larger rotations about more axes needed)",
                  result.conditioning, config.min_conditioning);
    result.warnings.emplace_back(buf);
  }
}

/// T_flange_camera by OpenCV's Park-Martin solver.
Result<Isometry> solveParkHandEye(const std::vector<HandEyeSample>& samples) {
  std::vector<cv::Mat> R_gripper2base, t_gripper2base, R_target2cam, t_target2cam;
  for (const HandEyeSample& s : samples) {
    cv::Mat R, t;
    cv::eigen2cv(Eigen::Matrix3d(s.T_base_flange.linear()), R);
    cv::eigen2cv(Eigen::Vector3d(s.T_base_flange.translation()), t);
    R_gripper2base.push_back(R);
    t_gripper2base.push_back(t);
    cv::Mat Rc, tc;
    cv::eigen2cv(Eigen::Matrix3d(s.T_camera_target.linear()), Rc);
    cv::eigen2cv(Eigen::Vector3d(s.T_camera_target.translation()), tc);
    R_target2cam.push_back(Rc);
    t_target2cam.push_back(tc);
  }
  cv::Mat R_cam2gripper, t_cam2gripper;
  try {
    cv::calibrateHandEye(R_gripper2base, t_gripper2base, R_target2cam, t_target2cam, R_cam2gripper, t_cam2gripper,
                         cv::CALIB_HAND_EYE_PARK);
  } catch (const cv::Exception& e) {
    return Error{std::string("hand-eye calibration: cv::calibrateHandEye failed: ") + e.what()};
  }
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  cv::cv2eigen(R_cam2gripper, R);
  cv::cv2eigen(t_cam2gripper, t);
  if (!R.allFinite() || !t.allFinite()) return Error{"hand-eye calibration: no solution (degenerate poses)"};
  Isometry T_flange_camera = Isometry::Identity();
  T_flange_camera.linear() = R;
  T_flange_camera.translation() = t;
  return T_flange_camera;
}

/// The residuals: how far the target's pose through each sample (base -> flange -> camera -> target) lies from
/// their mean, in position (per sample and RMS) and rotation (RMS).
void measureTargetSpread(const std::vector<HandEyeSample>& samples, HandEyeResult& result) {
  const int n = static_cast<int>(samples.size());
  std::vector<Eigen::Matrix3d> rotations;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<Isometry> targets;
  for (const HandEyeSample& s : samples) {
    targets.push_back(s.T_base_flange * result.T_flange_camera * s.T_camera_target);
    rotations.push_back(targets.back().linear());
    mean += targets.back().translation() / n;
  }
  const Eigen::Matrix3d R_mean = meanRotation(rotations);
  double sum_d = 0.0, sum_a = 0.0;
  for (const Isometry& T : targets) {
    sum_d += (T.translation() - mean).squaredNorm();
    result.sample_residual_mm.push_back((T.translation() - mean).norm() * 1e3);
    const double a = Eigen::AngleAxisd(R_mean.transpose() * T.linear()).angle() * kRadToDeg;
    sum_a += a * a;
  }
  result.residual_mm = std::sqrt(sum_d / n) * 1e3;
  result.residual_deg = std::sqrt(sum_a / n);
}

}  // namespace

Result<HandEyeResult> calibrateHandEyePark(const std::vector<HandEyeSample>& samples, const HandEyeConfig& config) {
  const int n = static_cast<int>(samples.size());
  if (n < config.min_poses) {
    return Error{"hand-eye calibration needs at least " + std::to_string(config.min_poses) +
                 " poses with the target seen, got " + std::to_string(n)};
  }
  for (int i = 0; i < n; ++i) {
    if (!samples[i].T_base_flange.matrix().allFinite() || !samples[i].T_camera_target.matrix().allFinite()) {
      return Error{"hand-eye calibration: sample " + std::to_string(i) + " has a non-finite pose"};
    }
  }
  HandEyeResult result;
  result.samples = n;
  // Degenerate sets (too little rotation, or all rotations about one axis) are warned about, not refused.
  measurePoseDiversity(samples, result);
  warnAboutPoses(n, config, result);
  auto T_flange_camera = solveParkHandEye(samples);
  if (!T_flange_camera) return T_flange_camera.failure();
  result.T_flange_camera = *T_flange_camera;
  measureTargetSpread(samples, result);
  return result;
}

}  // namespace leaf_probe
