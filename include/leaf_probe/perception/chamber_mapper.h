// Chamber mapping (paper, "3D mapping in a growth chamber"): every Kinect V2 view is filtered for flying pixels,
// back-projected into base_link, self-filtered against the boxes the planner already knows (the robot at the
// capture joints and the fixed chamber parts), and fused into an OctoMap with the camera as the sensor origin, so
// rays through space seen free clear what an earlier view left there. The map the planner and the plant separation
// use is the 2 mm VoxelGrid of the accepted points whose OctoMap cells are occupied.
//
// Used by the in-process job (ProbeJob) and by the kinect_mapper node. Not thread-safe: one caller at a time.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <Eigen/Core>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/geometry/obb.h"
#include "leaf_probe/perception/depth_image.h"

namespace leaf_probe {

/// OctoMap sensor model (log-odds occupancy per cell). Hit 0.7 and clamping 0.12..0.97 are OctoMap's defaults;
/// miss 0.35 (OctoMap: 0.4) makes a cell hit once free after two later views that see through it (log-odds
/// 0.85 - 2 x 0.62 < 0), not three: the job maps from three views. One such view alone does not clear it.
struct OctomapConfig {
  /// Cell edge. 2 cm: about the Kinect's depth noise at 1.3 m, half the planner's cell; 1 cm costs ~10x more
  /// (bench_chamber_mapper: ~1 s per view).
  double resolution_m = 0.02;
  double hit_probability = 0.7;
  double miss_probability = 0.35;
  double clamping_min_probability = 0.1192;
  double clamping_max_probability = 0.971;
  double occupancy_threshold = 0.5;  ///< a cell is occupied above this probability
  double max_range_m = 4.5;          ///< rays are integrated up to this range (longer ones only clear up to it)
};

struct ChamberMapperConfig {
  DepthFilterConfig depth_filter;
  double map_voxel_size_m = 0.002;  ///< paper: 2 mm VoxelGrid whenever a view is merged
  /// Points within this distance of a known box (robot at the capture joints, fixed chamber parts) are dropped:
  /// the planner has those parts in its model, and Kinect noise (~1 cm) must not turn a wall into obstacles.
  double self_filter_margin_m = 0.03;
  OctomapConfig octomap;
};

/// Reads the mapping keys from the reader of the `job.mapping` section into `config`: `voxel_size_m`,
/// `self_filter_margin_m`, `depth_filter: {min_range_m, max_range_m, max_neighbour_difference_m}` and the optional
/// `octomap: {resolution_m, hit_probability, miss_probability, clamping_min_probability, clamping_max_probability,
/// occupancy_threshold, max_range_m}`. Leaves `views` (the job's) alone; errors are reported by the caller's
/// finish(). For loadProbeJobConfig, so that the job and the node read the same keys the same way.
void readChamberMapperConfig(YamlReader& mapping, ChamberMapperConfig& config);

/// Loads the `job.mapping` section of a job file (config/job.yaml) strictly (`views` is the job's and is skipped).
Result<ChamberMapperConfig> loadChamberMapperConfig(const YAML::Node& root, const std::string& file);

/// What one view did to the map.
struct ViewUpdate {
  size_t pixels_valid = 0;   ///< pixels within the depth range after the flying-pixel filter = points back-projected
  size_t flying_pixels = 0;  ///< removed by the flying-pixel filter
  size_t self_filtered = 0;  ///< back-projected points inside a known box + margin (not inserted)
  size_t inserted = 0;       ///< points fused into the OctoMap (occupied endpoints of rays from the camera)
  size_t unconfirmed = 0;    ///< inserted points left out of the map: their cell was seen free more often than hit
  size_t cleared = 0;        ///< map points dropped because their cell was seen free in this view
  size_t map_points = 0;     ///< map size after the view (2 mm voxels in occupied cells)
  size_t occupied_cells = 0;
  double filter_ms = 0.0, octomap_ms = 0.0, voxel_ms = 0.0, total_ms = 0.0;
};

/// Totals over every view since construction or the last clear().
struct MapperStats {
  size_t views = 0;
  size_t flying_pixels = 0;
  size_t self_filtered = 0;
  size_t inserted = 0;
  size_t cleared = 0;
};

class ChamberMapper {
 public:
  explicit ChamberMapper(ChamberMapperConfig config = {});
  ~ChamberMapper();
  ChamberMapper(ChamberMapper&&) noexcept;
  ChamberMapper& operator=(ChamberMapper&&) noexcept;

  /// Filters, back-projects with `T_base_camera` (camera optical frame -> base_link), drops points inside
  /// `known_boxes` (base_link) + margin, fuses the rest into the OctoMap from the camera origin (the rays to the
  /// dropped points clear the cells they cross, their end cells are not updated) and updates the map. Fails, leaving
  /// the map unchanged, for a malformed image (size, intrinsics), a non-finite pose, or an image without a single pixel
  /// in the depth range.
  Result<ViewUpdate> addView(const DepthImage& image, const Isometry& T_base_camera,
                             const std::vector<Obb>& known_boxes);

  /// The fused map in base_link (2 mm voxel centroids in occupied cells).
  std::vector<Eigen::Vector3d> points() const;
  const std::vector<Eigen::Vector3f>& pointsFloat() const { return points_; }
  size_t size() const { return points_.size(); }
  bool empty() const { return points_.empty(); }

  /// Centres of the occupied OctoMap leaf cells (base_link); each has the edge `cellSize(i)`.
  std::vector<Eigen::Vector3d> occupiedCells(std::vector<double>* cell_sizes_m = nullptr) const;
  /// Occupancy probability of the cell holding `p`; -1 when the cell was never observed.
  double occupancy(const Eigen::Vector3d& p) const;
  /// Writes the OctoMap in OctoMap's binary format (.bt), for octovis or octomap_server.
  Status writeOctomap(const std::string& path) const;
  /// The same binary stream in memory (maximum likelihood: each cell free, occupied or never seen), for KinectSpace.
  std::string octomapBinary() const;

  /// Forgets every view.
  void clear();

  const MapperStats& stats() const { return stats_; }
  const ChamberMapperConfig& config() const { return config_; }

 private:
  struct Tree;
  ChamberMapperConfig config_;
  std::unique_ptr<Tree> tree_;
  std::vector<Eigen::Vector3f> points_;
  MapperStats stats_;
};

/// The Kinect's map as a job receives it (ChamberMapper::octomapBinary, also over ROS): which space its rays passed
/// through. The profilometer's shadows (ObservedSpace) are unknown only where the Kinect did not see through them
/// either: its oblique views look under leaves the top-down lines cannot.
class KinectSpace {
 public:
  KinectSpace();
  ~KinectSpace();
  KinectSpace(KinectSpace&&) noexcept;
  KinectSpace& operator=(KinectSpace&&) noexcept;
  /// Reads OctoMap's binary stream; fails on anything else (an empty or truncated stream).
  static Result<KinectSpace> fromOctomapBinary(const std::string& bytes);
  /// The cell holding p was seen, and seen free (not occupied, not never observed).
  bool seenFree(const Eigen::Vector3d& p) const;
  double resolution() const;
  size_t leafCells() const;

 private:
  struct Tree;
  std::unique_ptr<Tree> tree_;
};

}  // namespace leaf_probe
