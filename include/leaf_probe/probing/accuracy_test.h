// The paper's probing-accuracy test (section "Robotic probing accuracy", Figure 13) as a routine over the job's
// hardware seam, so it runs unchanged in process, through the node suite with mock hardware and on the robot:
// a 90 mm x 90 mm square face of a block, levelled and turned about the base X or Y axis by 0, +-30, +-60 deg, is
// scanned by the profilometer from above (line along base Y, laser sheet vertical, moving in X, as for the
// levelled face in the paper's Figure 11), the face is extracted from the scan (robust plane fit), and its centroid
// is probed perpendicularly with the job's own pose search, planner, validator and approach; three repeats.
// Errors are scored only where a truth exists (simulation; on the robot the operator measures, as in the paper):
// position error = distance of the achieved tool (probe tip) position from the true one (true centroid + stand-off
// along the true normal), angle error = angle of the true probe axis from the true face normal.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "leaf_probe/common/json.h"
#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/probing/probe_job.h"
#include "leaf_probe/probing/probe_spec.h"

namespace leaf_probe {

/// One surface orientation: the levelled face turned about base `axis` ('x' or 'y') by `angle_deg`.
struct AccuracyOrientation {
  char axis = 'x';
  double angle_deg = 0.0;
  std::string name() const;  ///< "x+30", "y-60", "x0"
};

struct AccuracyTestConfig {
  double face_size_m = 0.09;                      ///< paper: 90 mm x 90 mm
  double block_thickness_m = 0.03;                ///< below the face
  Eigen::Vector3d face_centre_m{0.85, 0.0, 0.0};  ///< nominal centroid of the face, where the operator puts it
  std::vector<AccuracyOrientation> orientations;  ///< default: x and y, each 0, +-30, +-60 deg (paper Fig. 13)
  int repeats = 3;                                ///< paper: three
  std::string probe = "raman_6mm";                ///< a perpendicular probe of config/probes.yaml
  double scan_range_m = 0.30;   ///< profilometer range to the face centroid at the middle of the sweep
  double scan_margin_m = 0.03;  ///< the sweep starts and ends this far beyond the face
  double crop_margin_m = 0.02;  ///< scan points kept this far around the nominal face
  // Face extraction (robust plane fit).
  double plane_inlier_m = 0.0005;  ///< a point within this of the plane belongs to it
  int ransac_iterations = 400;
  double max_normal_deviation_deg = 20.0;  ///< the face is sought within this of the nominal orientation
  double edge_quantile = 0.005;            ///< the face's edges: these quantiles of the inliers along each edge axis
  double min_face_fraction = 0.5;          ///< inliers needed, as a fraction of the face area at 1 mm spacing
  unsigned seed = 1;

  AccuracyTestConfig();
};

/// Reads the `accuracy:` section of config/accuracy.yaml (strict).
Result<AccuracyTestConfig> loadAccuracyTestConfig(const YAML::Node& node, const std::string& file);
/// Parses "x+30", "y-60", "x0" (the command line's --orientations).
Result<AccuracyOrientation> parseOrientation(const std::string& text);

/// The nominal face frame of an orientation: origin at the face centroid, z = outward normal, x and y along the
/// square's edges (the levelled face has them along base x and y).
Isometry nominalFacePose(const AccuracyTestConfig& config, const AccuracyOrientation& orientation);

/// The square face found in a scan.
struct FaceEstimate {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< towards the scanner
  size_t points = 0;                                  ///< scan points in the crop
  size_t inliers = 0;
  double rms_m = 0.0;                                ///< plane-fit RMS of the inliers
  Eigen::Vector2d size_m = Eigen::Vector2d::Zero();  ///< extent along the two edge axes (quantile to quantile)
};

/// Robust plane fit (RANSAC within max_normal_deviation_deg of the nominal normal, then least squares on the
/// inliers), the centroid half way between the edge quantiles along the nominal edge directions projected into the
/// plane (a mean would be pulled by uneven sampling and by strips of the side faces). Deterministic (config.seed).
Result<FaceEstimate> extractFace(const std::vector<Eigen::Vector3f>& points, const Isometry& T_base_face_nominal,
                                 const AccuracyTestConfig& config);

/// Where the probe really was at the measurement (simulation truth, or the operator's measurement).
struct ProbeTruth {
  Eigen::Vector3d tip_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< the probe axis, pointing from the probe towards the surface
};
/// The face as it really stands.
struct FaceTruth {
  Eigen::Vector3d centroid_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< outward
};
struct ProbeErrors {
  double position_m = 0.0;  ///< |true tip - (true centroid + stand-off x true normal)|
  double angle_deg = 0.0;   ///< angle between the true probe axis and the inward true normal
};
ProbeErrors scoreProbe(const ProbeTruth& probe, const FaceTruth& face, double standoff_m);

/// Mean and half-width of its two-sided 95% confidence interval (Student t, n - 1 degrees of freedom); ci95 is NaN
/// for fewer than two values, mean NaN for none.
struct MeanCi {
  double mean = 0.0;
  double ci95 = 0.0;
  size_t n = 0;
};
MeanCi meanCi95(const std::vector<double>& values);
/// Two-sided 95% Student t quantile for `dof` degrees of freedom (1.96 beyond the table).
double studentT95(size_t dof);

struct AccuracyTrial {
  std::string error;  ///< empty: probed (and scored when a truth exists)
  FaceEstimate face;
  ProbeAttempt attempt;
  std::optional<ProbeErrors> errors;
  std::optional<FaceTruth> truth;
  /// Perception alone (with a truth): the extracted centroid's distance from the true one, its normal's angle.
  std::optional<ProbeErrors> face_errors;
  double seconds = 0.0;
  bool ok() const { return error.empty(); }
};

struct OrientationResult {
  AccuracyOrientation orientation;
  std::vector<AccuracyTrial> trials;
  MeanCi position_mm;  ///< over the scored trials
  MeanCi angle_deg;
  size_t probed = 0;
  std::string error;  ///< why nothing was scored (unreachable, no face, setup failed); empty otherwise
};

struct AccuracyReport {
  std::vector<OrientationResult> orientations;
  MeanCi position_mm;  ///< over every scored trial
  MeanCi angle_deg;
};

/// Fills the statistics of each orientation and the overall ones from the trials' errors.
void summarizeAccuracy(AccuracyReport& report);
/// accuracy.json: {"orientations": [{"axis", "angle_deg", "repeats", "position_error_mm": {"mean", "ci95"},
/// "angle_error_deg": {"mean", "ci95"}, "probed", "error", "trials": [{"ok", errors, face estimate,
/// "true_face_centroid_m", "true_face_normal" (the truth that scored it, null without), ...}]}], "overall":
/// {"position_error_mm", "angle_error_deg"}}; NaN and Inf become null. `extra`: an object whose members are added at
/// the top level (may be empty).
std::string accuracyJson(const AccuracyReport& report, const Json& extra = Json::object());
/// The per-orientation table next to the paper's figures (paper: 1.5 +- 0.20 mm, 0.84 +- 0.18 deg overall).
std::string formatAccuracyTable(const AccuracyReport& report);

/// The routine: one trial = sweep over the nominal face, face extraction, perpendicular probe of its centroid.
/// The caller places the block (the operator, or the simulated world) and supplies the truth to score, if any.
class AccuracyRoutine {
 public:
  /// `job` provides the planned, validated moves (ProbeJob's single steps) on the hardware it was built with.
  AccuracyRoutine(const AccuracyTestConfig& config, const ProbeJobConfig& job_config, const ProbeSpec& probe,
                  ProbeJob& job);

  /// Sweep, extraction, probe, return to the start. `probe_truth` (may be empty) is asked right after the
  /// measurement; `face_truth` scores it.
  AccuracyTrial runTrial(const AccuracyOrientation& orientation,
                         const std::function<std::optional<ProbeTruth>()>& probe_truth,
                         const std::optional<FaceTruth>& face_truth);

  /// The sweep the routine makes over an orientation's nominal face: scanner pose at the start and the motion.
  void sweepFor(const AccuracyOrientation& orientation, Isometry& T_base_scanner, SweepMotion& motion,
                CropBox& crop) const;
  /// Points on the nominal block's surfaces (what the first moves avoid before the scan has seen it).
  std::vector<Eigen::Vector3d> nominalBlockPoints(const AccuracyOrientation& orientation) const;

 private:
  AccuracyTestConfig config_;
  ProbeJobConfig job_config_;
  ProbeSpec probe_;
  ProbeJob& job_;
};

}  // namespace leaf_probe
