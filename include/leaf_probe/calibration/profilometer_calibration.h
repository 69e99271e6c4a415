// Profilometer to flange calibration by planar constraints (paper "Individual plant extraction and scanning",
// after Carlson, Johansson and Robertsson 2015): a flat plate is put in several poses; in each, the profilometer
// takes several non-collinear lines, each with its flange pose T_base_flange. All points of one plate pose lie on
// one plane in base_link:  n_k . (T_base_flange * X * q) = d_k.
// Starting from the CAD guess of X = T_flange_scanner, each iteration
//   1. maps every point to base_link with the current X and fits each plate's plane by PCA;
//   2. solves the linearised least squares for an update of R_X, t_X and the planes together (Gauss-Newton on the
//      point-to-plane distances), applies it to R_X as R_X (I + [w]x) projected onto SO(3) (SVD) and to t_X;
// until X changes by less than the tolerances. Reports RMS point-to-plane per plane and overall per iteration
// (paper Figure 8).
#pragma once

#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"

namespace leaf_probe {

struct ProfileSample {
  Isometry T_base_flange = Isometry::Identity();  ///< flange pose while the line was taken
  std::vector<Eigen::Vector3d> points;            ///< valid points, profilometer_optical_frame (y = 0)
};

/// All lines taken on one plate pose.
struct PlateObservation {
  std::vector<ProfileSample> lines;
};

struct ProfilometerCalibrationConfig {
  int max_iterations = 30;
  double translation_tolerance_m = 1e-7;  ///< convergence: change of t_X per iteration
  double rotation_tolerance_rad = 1e-7;   ///< and of R_X
  int min_planes = 3;
  int min_lines_per_plane = 2;
  int min_points_per_line = 20;
  /// Smallest singular value of the stacked plane normals over sqrt(planes): below, the plates are (nearly)
  /// parallel or all tilted about one axis, and the translation along some direction is not observed.
  double min_normal_spread = 0.1;
  /// Smallest spread (m) of a plate's points across their main direction: below, the lines are collinear.
  double min_line_spread_m = 0.005;
};

struct CalibrationIteration {
  int iteration = 0;                ///< 0: the initial guess
  std::vector<double> plane_rms_m;  ///< RMS point-to-plane per plate pose
  double rms_m = 0.0;               ///< over all points
};

struct ProfilometerCalibrationResult {
  Isometry T_flange_scanner = Isometry::Identity();
  std::vector<CalibrationIteration> iterations;  ///< initial guess first
  int solver_iterations = 0;                     ///< updates until converged
  bool converged = false;
  int planes = 0, lines = 0, points = 0;
  std::vector<Eigen::Vector4d> planes_base;  ///< final (n, d) per plate, n . p = d
  std::vector<std::string> warnings;
};

/// Errors name what is missing or degenerate: too few plate poses, too few lines or points on a plate, collinear
/// lines, (nearly) parallel plates, non-finite poses or points.
Result<ProfilometerCalibrationResult> calibrateProfilometerPlanar(const std::vector<PlateObservation>& plates,
                                                                  const Isometry& initial_T_flange_scanner,
                                                                  const ProfilometerCalibrationConfig& config = {});

/// The RMS table (iterations x planes + overall, mm), like the paper's Figure 8 data.
std::string formatConvergenceTable(const ProfilometerCalibrationResult& result);
/// Figure 8 as a PNG: RMS (mm) per iteration, one thin line per plate and the overall RMS thick.
Status writeConvergencePlot(const ProfilometerCalibrationResult& result, const std::string& path);

}  // namespace leaf_probe
