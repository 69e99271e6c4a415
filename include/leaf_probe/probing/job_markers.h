// What a display shows of a probing job, as plain data (no message types): plant boxes, each plant's leaf
// segments in distinct colours, candidates with their normals, every attempt's outcome, the chosen probing poses
// and approaches, the path the arm is executing and the path of the latest probe move. The ROS side
// (ros/marker_conversions.h) turns the list into a visualization_msgs/MarkerArray; probe_coordinator fills it from
// the job's hooks as the job runs, results_viewer from a finished job's results folder (probing/results_folder.h).
// One namespace per kind (job_markers::kNamespaces), so that rviz can switch each on and off.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Core>

#include "leaf_probe/common/types.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/perception/plant_clustering.h"
#include "leaf_probe/probing/probe_job.h"
#include "leaf_probe/probing/results_log.h"
#include "leaf_probe/robot/ur_kinematics.h"

namespace leaf_probe {

struct Rgba {
  float r = 1.0f, g = 1.0f, b = 1.0f, a = 1.0f;
};

/// Colour number `index` (>= 0) of a sequence of distinct colours: golden-ratio hue steps that skip red, with
/// alternating value and saturation. The same sequence as scripts/report's segment_palette, so leaf segment k has
/// one colour in rviz and in Figure 10. Shared by every marker publisher (segments, plants).
Rgba distinctColour(int index);
/// Points rejected by region growing or the filters (the report's red, #e41a1c).
Rgba rejectedColour();
/// An attempt's outcome, as in scripts/report's figures (OUTCOME_COLOURS): probed #2ca02c, skipped #b0b0b0,
/// unreachable #ff7f0e, no_path #9467bd, execution_failed #000000.
Rgba outcomeColour(ProbeOutcome outcome);

struct MarkerData {
  enum class Type { kCube, kSphereList, kLineList, kLineStrip, kPoints, kText };
  std::string ns;
  int id = 0;
  Type type = Type::kPoints;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();       ///< cube centre, text anchor (base_link)
  Eigen::Vector3d scale = Eigen::Vector3d::Constant(0.01);  ///< cube size; point/sphere size; line width in x
  Rgba colour;
  std::vector<Eigen::Vector3d> points;
  std::vector<Rgba> colours;  ///< one per point, or empty: `colour` for all
  std::string text;
};

namespace job_markers {
constexpr const char* kPlantBoxes = "plant_boxes";
constexpr const char* kPlantLabels = "plant_labels";
constexpr const char* kSegments = "segments";
constexpr const char* kCandidates = "candidates";
constexpr const char* kCandidateNormals = "candidate_normals";
constexpr const char* kSegmentLabels = "segment_labels";  ///< "seg S" above each leaf segment (the files' ids)
constexpr const char* kOutcomes = "outcomes";  ///< one sphere list per outcome (id = outcome), at the targets; no text
/// Beside the plants: a sphere per outcome in its colour and its name (the outcomes' colours explained).
constexpr const char* kOutcomeLegend = "outcome_legend";
constexpr const char* kProbePoses = "probe_poses";    ///< flange to tip at each attempt's probing configuration
constexpr const char* kApproaches = "approaches";     ///< approach pose tip to the target
constexpr const char* kCurrentPath = "current_path";  ///< the tool tip along the path being executed
constexpr const char* kProbePath = "probe_path";      ///< the tool tip along the latest probe move (plan + approach)
constexpr const char* kNamespaces[] = {kPlantBoxes, kPlantLabels,      kSegments,    kSegmentLabels,
                                       kCandidates, kCandidateNormals, kOutcomes,    kOutcomeLegend,
                                       kProbePoses, kApproaches,       kCurrentPath, kProbePath};
}  // namespace job_markers

struct JobMarkerConfig {
  Eigen::Vector3d tip_in_flange_m = Eigen::Vector3d::Zero();  ///< the probe tip (calibration)
  double point_size_m = 0.002;
  double candidate_size_m = 0.004;
  double outcome_size_m = 0.008;
  double normal_length_m = 0.02;
  double line_width_m = 0.002;
  double path_width_m = 0.004;
  double box_alpha = 0.25;
  /// Approach drawn along the normal when the approach pose is unknown (a finished job's folder).
  double approach_distance_m = 0.10;
  int path_samples_per_segment = 10;  ///< tool tip samples between two waypoints of a path
  /// Segment points drawn per plant at most (every k-th point beyond it): a display, not the data; keeps the
  /// message small enough to republish during a job.
  size_t max_points_per_plant = 10000;
};

/// Accumulates what the job has shown so far; markers() is the whole picture (a display replaces what it had).
class JobMarkers {
 public:
  explicit JobMarkers(const JobMarkerConfig& config = {});

  void setPlants(const std::vector<PlantBox>& boxes);
  /// `labels`: per point, the segment id or -1 (rejected); sizes must match (else the points are not drawn).
  void setSegmentation(int plant_id, const std::vector<Eigen::Vector3f>& points, const std::vector<int>& labels,
                       const std::vector<ProbeTarget>& candidates);
  void setSegmentation(int plant_id, const LeafSegmentation& segmentation);
  /// The latest row for a candidate wins (a resumed or second pass replaces the first).
  void addAttempt(const ProbeAttempt& attempt, const AttemptMotion& motion = {});
  void setCurrentPath(const std::vector<JointVector>& path);
  void clear();

  std::vector<MarkerData> markers() const;

 private:
  struct Plant {
    std::vector<Eigen::Vector3f> points;
    std::vector<int> labels;
    std::vector<ProbeTarget> candidates;
  };
  struct Attempt {
    ProbeAttempt row;
    std::optional<Eigen::Vector3d> approach_tip;
  };
  std::vector<Eigen::Vector3d> tipPath(const std::vector<JointVector>& path) const;

  JobMarkerConfig config_;
  UrKinematics kinematics_;
  std::vector<PlantBox> boxes_;
  std::map<int, Plant> plants_;
  std::map<std::tuple<int, int, int>, Attempt> attempts_;
  std::vector<Eigen::Vector3d> current_path_;
  std::vector<Eigen::Vector3d> probe_path_;
};

}  // namespace leaf_probe
