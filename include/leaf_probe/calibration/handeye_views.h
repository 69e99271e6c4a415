// Hand-eye view planning: many candidate camera poses looking at the chessboard (varied distance, tilt off the
// board normal, direction and turn about the optical axis, the whole board well inside the image), from which the
// routine keeps the reachable, collision-free ones and picks the `count` that condition AX = XB best.
//
// Conditioning (Tsai and Lenz 1989, Park and Martin 1994): cv::calibrateHandEye PARK solves the rotation from the
// relative rotations' logarithms and the translation from the stacked (I - R_ij) t_X = ... over all pairs i < j.
// Per pair (I - R_ij)^T (I - R_ij) = 2 (1 - cos theta_ij) (I - a_ij a_ij^T): it is large only for large relative
// angles theta_ij and singular along the axis a_ij, so the smallest eigenvalue of the mean over the pairs is large
// only when the rotations are large and about non-parallel axes. That number is the measure the selection maximises
// (greedy, then an exchange pass); it is invariant to the unknown X (R_X only turns the axes).
#pragma once

#include <Eigen/Core>
#include <random>
#include <vector>

#include "leaf_probe/calibration/handeye_calibration.h"
#include "leaf_probe/common/camera.h"
#include "leaf_probe/common/types.h"

namespace leaf_probe {

struct HandEyeViewRanges {
  double min_distance_m = 0.55, max_distance_m = 0.90;  ///< camera to the board's centre
  double min_tilt_deg = 5.0, max_tilt_deg = 40.0;       ///< the viewing direction off the board normal
  double max_spin_deg = 60.0;                           ///< turn about the optical axis (either way)
  double aim_m = 0.03;                                  ///< the aim point within this of the centre (each axis)
  double image_margin_px = 25.0;  ///< the board (its outer squares) this far inside the image, with the CAD mount
};

/// `count` candidate camera poses (base_link) looking at the board, each with the whole board (its border squares
/// included) at least `image_margin_px` inside the image when the camera sits there. Deterministic for a seed.
std::vector<Isometry> handEyeCandidateViews(const ChessboardSpec& spec, const Isometry& T_base_target,
                                            const PinholeIntrinsics& intrinsics, const HandEyeViewRanges& ranges,
                                            int count, unsigned seed);

/// Whether anything of `obstacles` (other objects: plates, posts, map points; not the board) lies within
/// `radius_m` of a sight line from the camera at T_base_camera to the board's inner corners: such a view would
/// show the board partly hidden (a wrong or missing detection).
bool handEyeViewOccluded(const ChessboardSpec& spec, const Isometry& T_base_target, const Isometry& T_base_camera,
                         const std::vector<Eigen::Vector3d>& obstacles, double radius_m);

/// The smallest eigenvalue of the mean over all pairs i < j of (I - R_ij)^T (I - R_ij), R_ij the relative rotation
/// of flange poses i and j (0 for fewer than 3 poses or rotations about one axis; at most 4).
double handEyeConditioning(const std::vector<Isometry>& T_base_flange);

/// Indices of `count` of the candidate flange poses that maximise handEyeConditioning: the `fixed` ones (already
/// taken) first, then greedily the candidate that raises the measure most, then an exchange pass (a non-fixed member
/// swapped for an outside candidate while that raises it). `excluded[i]` (when given) removes candidate i.
/// Fewer than `count` when there are not enough candidates.
std::vector<size_t> selectHandEyeViews(const std::vector<Isometry>& candidates, int count,
                                       const std::vector<size_t>& fixed = {}, const std::vector<bool>& excluded = {});

}  // namespace leaf_probe
