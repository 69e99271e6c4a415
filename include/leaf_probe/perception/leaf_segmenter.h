// Leaf segmentation and probing candidates (paper "Leaf segmentation and extraction of probing points and
// directions", Tables 2 and 3): PCA normals, region growing with smoothness constraint, filtering by size (and
// optionally position), VCCS supervoxels per leaf segment and a plane fit per supervoxel; then a probe-scale test
// of what the candidate is: a patch of the probe's footprint plus a margin around the most central point of the
// supervoxel must be flat to the RMS limit, nearly planar (not a tube: stems, petioles, rims, stakes), face the
// probe (normal within max_normal_tilt_deg of normal_up) and lie inside the leaf (distance to the segment's
// edge); narrow segments (no room for the patch) are rejected. Resolution-dependent parameters can be derived
// from the measured point spacing and noise (auto_resolution).
//
// The PCL algorithm headers stay in src/perception/leaf_segmenter.cpp; this header exposes plain structs.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"

namespace YAML {
class Node;
}

namespace leaf_probe {

struct LeafSegmenterConfig {
  /// Point spacing of the cloud the stages work on; the input is regularised by a VoxelGrid of this size.
  double voxel_size_m = 0.001;
  /// Neighbours of the PCA normal estimation (9: the point and its 3 x 3 ring on the voxel lattice).
  int normal_neighbours = 9;
  /// true: exact k nearest neighbours (as PCL's kd-tree); false: the k nearest among the 26 adjacent voxels.
  bool exact_neighbours = false;
  /// Normals are flipped to point along this direction (the profilometer looks down from above).
  std::array<double, 3> normal_up = {0.0, 0.0, 1.0};

  // Region growing (Table 2). Cluster sizes are given for a 1 mm voxel and scaled by (1 mm / voxel)^2, so a
  // segment keeps the same area limits at any resolution.
  int rg_neighbours = 6;
  double rg_residual_threshold_m = 0.01;
  double rg_smoothness_deg = 7.0;
  double rg_curvature_threshold = 1.0;
  int rg_min_cluster_points_at_1mm = 1000;
  int rg_max_cluster_points_at_1mm = 10000;

  /// Position filter: segments whose centroid is outside this base_link box are rejected.
  std::array<double, 3> segment_box_min_m = {-1e3, -1e3, -1e3};
  std::array<double, 3> segment_box_max_m = {1e3, 1e3, 1e3};

  // Supervoxels (Table 3).
  double sv_voxel_resolution_m = 0.001;
  double sv_seed_resolution_m = 0.02;
  double sv_spatial_importance = 0.5;
  double sv_normal_importance = 1.0;
  double sv_color_importance = 0.0;
  bool sv_use_single_camera_transform = false;
  /// Supervoxels with fewer points give unreliable plane fits and are skipped.
  int sv_min_points = 30;

  /// Candidates keep supervoxels whose plane-fit RMS is below this (paper: 0.5 mm).
  double max_plane_rms_m = 0.0005;

  /// Worker threads for normals and per-segment supervoxels; 0 = hardware concurrency.
  int threads = 0;

  /// Scale sanity checks (a cloud in millimetres by mistake): largest allowed extent and median spacing.
  double max_extent_m = 20.0;
  double max_median_spacing_m = 0.05;

  // Probe-scale candidate test. The patch radius is probe_footprint_m / 2 + patch_margin_m.
  /// Diameter of the probe's footprint on the leaf (config/probes.yaml footprint_diameter_m of the probe used).
  double probe_footprint_m = 0.006;
  double patch_margin_m = 0.001;
  /// Largest principal curvature over the patch (quadric fit): tubes (stems, petioles, rims, stakes) exceed it.
  double max_patch_curvature_per_m = 60.0;
  /// Largest angle between the patch normal and normal_up (the probe approaches from above).
  double max_normal_tilt_deg = 75.0;
  /// Segments narrower than the patch diameter (4 sigma across, PCA) cannot hold a candidate and are rejected.
  bool reject_narrow_segments = true;
  /// Soil found in the cloud (the dominant level of near-horizontal points in the lowest 30 % of the plant, with
  /// at least 5 cm of plant above it, all around the plant): segments whose centroid is less than this above it
  /// are rejected.
  double soil_clearance_m = 0.015;

  /// Derive voxel size, neighbour counts, supervoxel sizes and the RMS limit from the measured point spacing and
  /// noise of the input (deriveConfigFromData); the figures are reported either way.
  bool auto_resolution = false;
  /// auto_resolution: the RMS limit is at least this many times the measured noise.
  double noise_rms_factor = 1.5;

  // Coarse, noisy data (photogrammetry, depth cameras; the `coarse` preset). The defaults keep the paper's tests.
  /// Edge test over at least this many nearest neighbours (0: a fixed 2.5-voxel radius): irregular samples leave
  /// gaps inside a surface that a fixed radius takes for edges.
  int edge_neighbours = 0;
  /// Curvature limits are exceeded only by more than this many standard errors of the quadric fit (0: as measured).
  double curvature_noise_z = 0.0;
  /// Organ-scale shape test (0: off): the quadric fitted to every point within this radius of the candidate must
  /// bend less than max_organ_curvature_per_m (stems, sheaths, stakes and rims are tubes; blades bend gently).
  double organ_radius_m = 0.0;
  double max_organ_curvature_per_m = 40.0;
  /// The target is the chosen point's foot on the patch's fitted plane (false: the input point itself, as in the
  /// paper); on noisy data a single sample lies a noise sigma off the surface.
  bool project_target_to_patch = false;

  /// Named presets (leaf_segmentation.presets in perception.yaml): overrides of the keys above, checked when loaded
  /// and applied by applyLeafSegmenterPreset onto the config as the caller leaves it. With auto_resolution, data
  /// whose measured noise needs an RMS limit above max_plane_rms_m (noise_rms_factor x noise) gets `coarse`.
  std::map<std::string, std::shared_ptr<const YAML::Node>> presets;
  std::string presets_file;
  /// The preset applied to this config (empty: none).
  std::string preset;

  /// Patch radius of the probe-scale test.
  double patchRadius() const { return 0.5 * probe_footprint_m + patch_margin_m; }

  /// Effective region-growing cluster limits at this config's voxel size.
  int minClusterPoints() const;
  int maxClusterPoints() const;
};

/// Point spacing and noise measured on a cloud (after the configured voxel grid).
struct CloudFigures {
  bool soil_found = false;
  double soil_height_m = 0.0;  ///< along normal_up
  double spacing_m = 0.0;      ///< median surface area per point, as a spacing: sqrt(pi r16^2 / 16)
  double noise_m = 0.0;  ///< RMS distance of points from their local plane (16 nearest neighbours), smoother quarter
  size_t samples = 0;
};

/// The parameters the segmenter ran with, as reported in the output.
struct EffectiveParameters {
  bool auto_resolution = false;
  std::string preset;  ///< the preset used (empty: none)
  double voxel_size_m = 0.0;
  int normal_neighbours = 0;
  int rg_neighbours = 0;
  int min_cluster_points = 0;
  int max_cluster_points = 0;
  double sv_voxel_resolution_m = 0.0;
  double sv_seed_resolution_m = 0.0;
  int sv_min_points = 0;
  double max_plane_rms_m = 0.0;
  double patch_radius_m = 0.0;
};

/// Resolution-dependent parameters for data of this spacing and noise: voxel = max(configured, spacing);
/// normal neighbours enough for a normal error well inside the smoothness angle at this noise; exact neighbours;
/// supervoxel voxel = voxel, seed >= 8 voxels and >= 2 patch radii; sv_min_points scaled by the voxel area; RMS
/// limit >= noise_rms_factor x noise. Warnings say when the data is outside what the method can handle.
LeafSegmenterConfig deriveConfigFromData(const LeafSegmenterConfig& base, const CloudFigures& figures,
                                         std::vector<std::string>* warnings = nullptr);

/// Reads the `leaf_segmentation` section of config/perception.yaml, with its presets.
Result<LeafSegmenterConfig> loadLeafSegmenterConfig(const YAML::Node& node, const std::string& file);

/// `base` with the overrides of its preset `name` (segment_leaves --preset NAME); an unknown name is an error.
Result<LeafSegmenterConfig> applyLeafSegmenterPreset(const LeafSegmenterConfig& base, const std::string& name);

struct LeafSegmentInfo {
  uint32_t id = 0;
  size_t points = 0;
  double area_m2 = 0.0;  ///< points x voxel area
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::vector<int> indices;  ///< into LeafSegmentation::cloud
  double length_m = 0.0;     ///< 4 sigma along the first principal axis
  double width_m = 0.0;      ///< 4 sigma along the second
  double elongation = 0.0;   ///< length / width
};

struct ProbeTarget {
  uint32_t segment = 0;
  /// An input point (the most central of the supervoxel), or its foot on the patch plane (project_target_to_patch).
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< fitted plane normal, oriented along normal_up
  double rms_m = 0.0;                                 ///< plane-fit RMS of the supervoxel (paper)
  size_t supervoxel_points = 0;
  /// Probe-scale patch around `position`: the largest radius (>= the required one) over which it stays flat to the
  /// RMS limit, its RMS and largest principal curvature at the required radius, the distance to the segment's
  /// edge (along the surface), and the ranking score (larger is better: large, flat, central).
  double patch_radius_m = 0.0;
  double patch_rms_m = 0.0;
  double patch_curvature_per_m = 0.0;
  double edge_distance_m = 0.0;
  double score = 0.0;
};

/// Why supervoxels did not become candidates (counts).
struct CandidateRejections {
  size_t small_or_rough_supervoxel = 0;  ///< paper test: too few points or plane-fit RMS above the limit
  size_t near_edge = 0;                  ///< edge distance below the patch radius
  size_t rough_patch = 0;                ///< patch RMS above the limit
  size_t curved_patch = 0;               ///< tube-like: principal curvature above the limit
  size_t tilted = 0;                     ///< normal too far from normal_up
  size_t round_organ = 0;                ///< organ-scale shape test: part of a tube (stem, sheath, stake, rim)
};

/// Why a spot is not a probing candidate (ProbeSpotTester; the same tests as the segmenter's candidates).
enum class SpotRejection {
  kNone,         ///< it is a candidate
  kOffSegment,   ///< no point of the segment within a patch radius of the spot
  kNearEdge,     ///< edge distance below the patch radius
  kRoughPatch,   ///< patch RMS above the limit
  kCurvedPatch,  ///< tube-like: principal curvature above the limit
  kTilted,       ///< normal too far from normal_up
  kRoundOrgan,   ///< organ-scale shape test: part of a tube
};
std::string toString(SpotRejection rejection);

/// The segmenter's probe-scale candidate test at any point of a segment, not only at supervoxel centres (a revisit
/// evaluates candidates at the spot probed last time and around it). A spot is the segment's point nearest the
/// query (within a patch radius), tested exactly as the segmenter tests the most central member of a supervoxel:
/// edge distance (from the segmentation's own edge distances), patch flatness, curvature, tilt and organ shape, with
/// the configuration the segmentation ran with. Made by LeafSegmenter::segment; immutable and thread-safe.
class ProbeSpotTester {
 public:
  struct Data;
  explicit ProbeSpotTester(std::shared_ptr<const Data> data) : data_(std::move(data)) {}

  struct Spot {
    std::optional<ProbeTarget> target;  ///< the candidate there (rms_m = its patch RMS, supervoxel_points = 0)
    SpotRejection rejection = SpotRejection::kNone;
  };
  /// The candidate at `point` of segment `segment` (a LeafSegmentInfo::id), or why there is none.
  Spot test(uint32_t segment, const Eigen::Vector3d& point) const;

  /// What candidatesAround tested.
  struct AroundCounts {
    size_t spots = 0;   ///< spots tested
    size_t passed = 0;  ///< of those, candidates
    std::map<SpotRejection, size_t> rejected;
  };
  /// Candidates of the segment at and around `centre`, nearest first: the spot nearest the centre, then the
  /// segment's points picked by distance from the centre, each at least `spacing_m` from every spot picked before
  /// (rings of growing radius across the leaf's surface), up to `max_distance_m` from the centre; each tested by
  /// test(). Only the candidates are returned; `counts` (optional) says what was tested.
  std::vector<ProbeTarget> candidatesAround(uint32_t segment, const Eigen::Vector3d& centre, double spacing_m,
                                            double max_distance_m, AroundCounts* counts = nullptr) const;

  /// The patch radius of the test (the probe's footprint / 2 + margin, as the segmentation ran).
  double patchRadius() const;

 private:
  std::shared_ptr<const Data> data_;
};

struct SegmentationTimings {
  double preprocess_ms = 0.0;  ///< validation, scale checks, voxel grid
  double neighbours_ms = 0.0;  ///< shared k-nearest-neighbour lists (ours only; PCL's are inside its stages)
  double normals_ms = 0.0;
  double region_growing_ms = 0.0;
  double supervoxels_ms = 0.0;  ///< supervoxels, plane fits, probe-scale tests and targets
  double total_ms = 0.0;
};

struct LeafSegmentation {
  /// The voxelised cloud every index refers to.
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud;
  /// Per point of `cloud`: the segment id, or -1 when region growing or the filters rejected it.
  std::vector<int> labels;
  std::vector<LeafSegmentInfo> segments;
  std::vector<ProbeTarget> candidates;
  SegmentationTimings timings;
  size_t rejected_clusters_size = 0;
  size_t rejected_clusters_position = 0;
  /// Narrower than the probe patch, or a wall (almost all of it steeper than the tilt limit).
  size_t rejected_clusters_shape = 0;
  size_t rejected_clusters_soil = 0;  ///< at the level of the soil found in the cloud
  CandidateRejections rejected_candidates;
  CloudFigures figures;
  EffectiveParameters parameters;
  /// Why there are no segments or no candidates (empty otherwise), and other non-fatal findings.
  std::string empty_reason;
  std::vector<std::string> warnings;
  /// The candidate test at any point of a segment; null when the segmentation came from elsewhere (another process,
  /// the plain PCL pipeline).
  std::shared_ptr<const ProbeSpotTester> spot_tester;
};

class LeafSegmenter {
 public:
  explicit LeafSegmenter(LeafSegmenterConfig config);

  /// Fails (with a message saying what is wrong) for an empty, all-invalid or mis-scaled cloud. A valid cloud in
  /// which nothing passes the filters gives an empty result whose empty_reason says why. Thread-safe.
  Result<LeafSegmentation> segment(const pcl::PointCloud<pcl::PointXYZ>& cloud) const;

  /// The spot tester (LeafSegmentation::spot_tester) of a segmentation made in another process, whose answer cannot
  /// carry one (the leaf_segmenter node's: voxel cloud, labels, segments, figures and effective parameters): the test
  /// segment() builds, rebuilt with this segmenter's configuration. Fails, naming the parameter, when this
  /// configuration would not have run with the answer's effective parameters for its figures (the node runs another
  /// configuration), and for an answer without a cloud or whose labels and indices do not fit it.
  Result<std::shared_ptr<const ProbeSpotTester>> spotTesterFor(const LeafSegmentation& received) const;

  const LeafSegmenterConfig& config() const { return config_; }

 private:
  LeafSegmenterConfig config_;
};

/// The paper's pipeline done plainly with single-threaded PCL (NormalEstimation, RegionGrowing,
/// SupervoxelClustering on each segment computing its own normals), for benchmarks and cross-checks.
Result<LeafSegmentation> segmentLeavesPlainPcl(const pcl::PointCloud<pcl::PointXYZ>& cloud,
                                               const LeafSegmenterConfig& config);

}  // namespace leaf_probe
