// Leaf identity across days (docs/architecture.md section 10): two scans of ONE plant (before = the plant's last scan,
// after = today's), each with its leaf segments, are registered after -> before (a rigid turn about the vertical pot
// axis plus a shift: pots are turned and moved between days), and the segments are assigned to each other by an optimal
// one-to-one assignment (Hungarian) over a cost of overlap after registration, centroid distance, normal angle, area
// ratio (growth allowed) and where the leaf joins the stem. Unmatched after-segments are new leaves, unmatched
// before-segments are missing (not seen today; never deleted).
//
// Plain structs only: the PCL headers stay in src/perception/leaf_tracking.cpp. docs/perception.md, "Leaf tracking".
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"

namespace leaf_probe {

struct LeafSegmentation;

struct LeafTrackingConfig {
  /// The plant's vertical axis when no pot anchor is given (base_link z: the chamber floor is level).
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();

  // Registration after -> before: a turn about the vertical axis and a 3D shift (4 degrees of freedom), first by a
  // coarse search over the turn, then by trimmed point-to-point ICP from the best few turns.
  /// Both clouds are thinned to this voxel size for registration (the segment matching uses every point).
  double registration_voxel_m = 0.003;
  /// Registration ignores what lies less than this above the pot rim (anchor) or the lowest points (soil, rim or
  /// the stem's foot): round about the axis, they hold no turn, and a scanned soil disc would outweigh the plant.
  double registration_floor_m = 0.015;
  /// Coarse search over the turn: +-range in steps (pots get turned by up to ~30 deg a day).
  double yaw_search_range_deg = 60.0;
  double yaw_search_step_deg = 4.0;
  /// Each turn's shift across the axis: a grid of +-range in steps (the plant's centre, estimated on each day from
  /// what stands above the soil, moves by a few cm with growth and occlusion), then closest-point steps.
  double coarse_shift_range_m = 0.04;
  /// And along the axis, +-this in the same steps (the lowest points the pivots stand on are not the same each day).
  double coarse_lift_range_m = 0.03;
  double coarse_shift_step_m = 0.01;
  /// The best this many turns of the coarse search are refined by ICP; the best fit wins.
  int icp_starts = 3;
  int icp_max_iterations = 40;
  /// Threads of the coarse search (0: one per core); the result does not depend on it.
  int threads = 0;
  /// Correspondence distance: starts here and shrinks to the minimum as the fit converges.
  double icp_max_correspondence_m = 0.02;
  double icp_min_correspondence_m = 0.004;
  /// Trimmed ICP: only this share of the closest pairs fits the transform, so that grown, tilted, new and cut leaves
  /// do not pull it; the stem, the pot and the leaves that hardly changed carry it.
  double icp_trim_fraction = 0.6;
  /// Converged when the update is below these.
  double icp_converged_m = 5e-5;
  double icp_converged_deg = 0.01;
  /// Points at most this far above the lowest registered point weigh icp_low_weight times more (the stem and the
  /// lower leaves move least between days).
  double low_band_m = 0.06;
  double icp_low_weight = 2.0;
  /// A registration is refused (no leaf is re-identified: today's are new, the known ones missing) when its trimmed
  /// RMS is above this or its inlier share below the next: a wrong turn files leaves under another leaf's id, which
  /// is worse for a series than a new id. Right registrations of grown plants fit 1.2-3.6 mm with 46-96 % inliers
  /// (the unit test's 16 plants, 3 soybean pots over 3 days); wrong ones 4.6-22 mm with 13-35 %.
  double max_registration_rms_m = 0.004;
  double min_registration_inliers = 0.4;

  // Matching (in the before frame, after registration).
  /// A point of one segment overlaps the other when the other has a point within this.
  double overlap_distance_m = 0.005;
  /// Gates: pairs beyond any of these are impossible.
  double max_centroid_distance_m = 0.05;
  double max_normal_angle_deg = 40.0;
  double max_base_distance_m = 0.035;
  /// Area after / area before (growth allowed: a leaf grows up to ~56 % a day in area; occlusion can cut either).
  double min_area_ratio = 0.4;
  double max_area_ratio = 3.0;
  /// Pairs that overlap by less than this are impossible unless their centroids are within close_centroid_m.
  double min_overlap = 0.1;
  double close_centroid_m = 0.015;
  /// Cost = sum of weights x terms, each term in 0..1: (1 - overlap), centroid distance / gate, normal angle / gate,
  /// |log(area ratio)| / log(max_area_ratio), base distance / gate.
  double weight_overlap = 1.0;
  double weight_centroid = 1.0;
  double weight_normal = 0.5;
  double weight_area = 0.3;
  double weight_base = 0.7;
  /// A pair costing more than this is left unmatched (new + missing is cheaper).
  double max_pair_cost = 2.0;
  /// Grid of the interior-point search (the points reported on each leaf), about twice the point spacing.
  double interior_cell_m = 0.002;
  /// Grid cells whose points spread wider than this across the segment plane hold two layers (overlapping leaves).
  double interior_layer_m = 0.0015;
  /// A pair's two points: where the registered surfaces of both days lie within this of each other.
  double same_spot_m = 0.0015;

  /// Sanity checks: a cloud in millimetres by mistake (extent or coordinates far beyond a plant in metres).
  double max_plant_extent_m = 5.0;
  double max_coordinate_m = 50.0;
};

/// The pot as the stable part of the plant: rim (or soil) centre and its axis (up).
struct PotAnchor {
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
};

struct TrackedSegment {
  uint32_t id = 0;
  std::vector<int> indices;  ///< into PlantLeaves::points
  /// Zero normal or area: computed from the points (PCA normal oriented along `up`; area from the point count is
  /// not possible, so give it: LeafSegmentInfo::area_m2).
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double area_m2 = 0.0;
};

struct PlantLeaves {
  std::vector<Eigen::Vector3f> points;  ///< the whole plant (leaves, stem, pot rim if scanned), metres
  std::vector<TrackedSegment> segments;
  std::optional<PotAnchor> pot;
};

/// The segments of a LeafSegmentation (its voxelised cloud, ids, areas, centroids; normals by PCA).
PlantLeaves plantLeavesFromSegmentation(const LeafSegmentation& segmentation,
                                        const std::optional<PotAnchor>& pot = std::nullopt);

struct PlantRegistration {
  Eigen::Isometry3d T_before_after = Eigen::Isometry3d::Identity();  ///< maps after points into the before frame
  double turn_deg = 0.0;                                             ///< about the vertical axis
  double fitness_rms_m = 0.0;                                        ///< RMS of the trimmed closest-point distances
  double inlier_fraction = 0.0;  ///< share of after points within icp_min_correspondence_m of a before point
  int iterations = 0;
  /// False: too poor a fit to trust (max_registration_rms_m, min_registration_inliers); `refusal` says why, and
  /// matchLeaves pairs nothing.
  bool accepted = true;
  std::string refusal;
};

struct LeafPair {
  uint32_t before_id = 0;
  uint32_t after_id = 0;
  double cost = 0.0;
  double overlap = 0.0;              ///< larger of the two directions' shares of overlapping points
  double centroid_distance_m = 0.0;  ///< after registration
  double normal_angle_deg = 0.0;
  double area_ratio = 0.0;  ///< after / before
  double base_distance_m = 0.0;
  /// A point ON the leaf on each day, in that day's own frame (elements of PlantLeaves::points): the deepest spot
  /// inside the before segment (farthest from its outline) where the registered after segment lies within
  /// same_spot_m of it, and that after point; so both name the same spot even when a segment holds several leaves.
  Eigen::Vector3d before_point = Eigen::Vector3d::Zero();
  Eigen::Vector3d after_point = Eigen::Vector3d::Zero();
};

/// A leaf seen on one day only, and a point on it (the segment point deepest inside it), in that day's frame.
struct UnpairedLeaf {
  uint32_t id = 0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
};

struct LeafMatchingTimings {
  double registration_ms = 0.0;
  double matching_ms = 0.0;
  double total_ms = 0.0;
};

struct LeafMatching {
  std::vector<LeafPair> pairs;               ///< sorted by before_id
  std::vector<uint32_t> new_ids;             ///< after segments that are no known leaf
  std::vector<uint32_t> missing_ids;         ///< before segments not seen after
  std::vector<UnpairedLeaf> new_leaves;      ///< as new_ids, with points
  std::vector<UnpairedLeaf> missing_leaves;  ///< as missing_ids, with points
  PlantRegistration registration;
  LeafMatchingTimings timings;
};

/// Registers `after` to `before` and assigns its segments. Fails with a message for empty or non-finite clouds,
/// clouds that look like millimetres, segment indices out of range, and a plant without leaf segments on either
/// day. Thread-safe.
Result<LeafMatching> matchLeaves(const PlantLeaves& before, const PlantLeaves& after, const LeafTrackingConfig& config);

/// The registration step alone (after -> before), on whole clouds.
Result<PlantRegistration> registerPlant(const PlantLeaves& before, const PlantLeaves& after,
                                        const LeafTrackingConfig& config);

/// Optimal assignment (Hungarian / Kuhn-Munkres, O(n^3)) of rows to columns minimising the summed cost of a
/// rectangular matrix; entries >= `forbidden` are never chosen. Returns the column of each row, -1 = unassigned.
std::vector<int> solveAssignment(const Eigen::MatrixXd& cost, double forbidden = 1e9);

/// Checks that points look like a plant in metres (finite, not empty, extent and coordinates within the limits).
Status checkPlantCloudMetres(const std::vector<Eigen::Vector3f>& points, const LeafTrackingConfig& config);

}  // namespace leaf_probe
