#include "leaf_probe/perception/chamber_mapper.h"

#include <octomap/OcTree.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <chrono>
#include <cmath>
#include <sstream>
#include <utility>

#include "leaf_probe/common/stopwatch.h"
#include "leaf_probe/perception/voxel_neighbours.h"

namespace leaf_probe {

namespace {

using Clock = std::chrono::steady_clock;

/// A known box grown by the margin, with a bounding sphere for a cheap rejection first.
struct GrownBox {
  Eigen::Vector3f center;
  Eigen::Matrix3f axes_transposed;
  Eigen::Vector3f half_m;
  float radius2_m2;

  GrownBox(const Obb& box, double margin_m)
      : center(box.center.cast<float>()),
        axes_transposed(box.axes.transpose().cast<float>()),
        half_m((box.half_extents_m.array() + margin_m).matrix().cast<float>()),
        radius2_m2(half_m.squaredNorm()) {}

  bool contains(const Eigen::Vector3f& p) const {
    const Eigen::Vector3f d = p - center;
    if (d.squaredNorm() > radius2_m2) return false;
    return ((axes_transposed * d).array().abs() <= half_m.array()).all();
  }
};

bool intrinsicsFinite(const PinholeIntrinsics& k) {
  return std::isfinite(k.fx) && std::isfinite(k.fy) && std::isfinite(k.cx) && std::isfinite(k.cy);
}

// Self-filter: the robot and the chamber parts are in the planner's model already. Splits `points` into those
// outside every known box grown by margin_m (`accepted`, and as `scan`) and those inside one (`known_scan`);
// returns how many were inside.
size_t selfFilter(const std::vector<Eigen::Vector3f>& points, const std::vector<Obb>& known_boxes, double margin_m,
                  octomap::Pointcloud& scan, octomap::Pointcloud& known_scan, std::vector<Eigen::Vector3f>& accepted) {
  std::vector<GrownBox> boxes;
  boxes.reserve(known_boxes.size());
  for (const Obb& box : known_boxes) boxes.emplace_back(box, margin_m);
  scan.reserve(points.size());
  accepted.reserve(points.size());
  size_t self_filtered = 0;
  for (const Eigen::Vector3f& p : points) {
    bool known = false;
    for (const GrownBox& box : boxes) {
      if (box.contains(p)) {
        known = true;
        break;
      }
    }
    if (known) {
      ++self_filtered;
      known_scan.push_back(p.x(), p.y(), p.z());
      continue;
    }
    accepted.push_back(p);
    scan.push_back(p.x(), p.y(), p.z());
  }
  return self_filtered;
}

// The rays of one view from origin_m into `tree` (see addView); the rays to known points only free cells.
void fuseRays(octomap::OcTree& tree, const Eigen::Vector3d& origin_m, const octomap::Pointcloud& scan,
              const octomap::Pointcloud& known_scan, double max_range_m) {
  const octomap::point3d origin(origin_m.x(), origin_m.y(), origin_m.z());
  octomap::KeySet free_cells, occupied_cells;
  tree.computeDiscreteUpdate(scan, origin, free_cells, occupied_cells, max_range_m);
  if (known_scan.size() > 0) {
    octomap::KeySet known_free, known_ends;
    tree.computeDiscreteUpdate(known_scan, origin, known_free, known_ends, max_range_m);
    for (const octomap::OcTreeKey& key : known_free) {
      if (!occupied_cells.count(key)) free_cells.insert(key);
    }
  }
  for (const octomap::OcTreeKey& key : free_cells) tree.updateNode(key, false, /*lazy_eval=*/true);
  for (const octomap::OcTreeKey& key : occupied_cells) tree.updateNode(key, true, /*lazy_eval=*/true);
  tree.updateInnerOccupancy();  // once per view instead of once per updated cell
  tree.prune();                 // merges the clamped free space: fewer nodes to search and keep
}

}  // namespace

void readChamberMapperConfig(YamlReader& mapping, ChamberMapperConfig& c) {
  mapping.read("voxel_size_m", c.map_voxel_size_m, 0.0005, 0.05);
  mapping.read("self_filter_margin_m", c.self_filter_margin_m, 0.0, 0.2);
  YamlReader depth = mapping.child("depth_filter");
  depth.read("min_range_m", c.depth_filter.min_range_m, 0.0, 10.0);
  depth.read("max_range_m", c.depth_filter.max_range_m, 0.0, 10.0);
  depth.read("max_neighbour_difference_m", c.depth_filter.max_neighbour_difference_m, 0.001, 1.0);
  if (c.depth_filter.min_range_m >= c.depth_filter.max_range_m) {
    depth.fail("min_range_m", "must be less than max_range_m");
  }
  if (!mapping.has("octomap")) return;
  YamlReader o = mapping.child("octomap");
  OctomapConfig& m = c.octomap;
  o.read("resolution_m", m.resolution_m, 0.001, 0.5);
  o.read("hit_probability", m.hit_probability, 0.5001, 0.9999);
  o.read("miss_probability", m.miss_probability, 0.0001, 0.4999);
  o.read("clamping_min_probability", m.clamping_min_probability, 0.0001, 0.4999);
  o.read("clamping_max_probability", m.clamping_max_probability, 0.5001, 0.9999);
  o.read("occupancy_threshold", m.occupancy_threshold, 0.0001, 0.9999);
  o.read("max_range_m", m.max_range_m, 0.1, 20.0);
  if (m.occupancy_threshold <= m.clamping_min_probability || m.occupancy_threshold >= m.clamping_max_probability) {
    o.fail("occupancy_threshold", "must lie between clamping_min_probability and clamping_max_probability");
  }
  if (m.occupancy_threshold >= m.hit_probability) {
    o.fail("occupancy_threshold", "must be below hit_probability, or no cell ever becomes occupied");
  }
}

Result<ChamberMapperConfig> loadChamberMapperConfig(const YAML::Node& root, const std::string& file) {
  const YAML::Node& const_root = root;
  if (!const_root.IsMap() || !const_root["job"]) return Error{file + ": no 'job' section (expected a job file)"};
  const YAML::Node& job = const_root["job"];
  if (!job.IsMap()) return Error{file + ": job must be a map"};
  YamlReader mapping(job["mapping"], file, "job.mapping");
  ChamberMapperConfig config;
  readChamberMapperConfig(mapping, config);
  mapping.has("views");  // the imaging poses belong to the job (loadProbeJobConfig)
  if (auto status = mapping.finish(); !status) return Error{status.error()};
  return config;
}

struct ChamberMapper::Tree {
  explicit Tree(const OctomapConfig& c) : octree(c.resolution_m) {
    octree.setProbHit(c.hit_probability);
    octree.setProbMiss(c.miss_probability);
    octree.setClampingThresMin(c.clamping_min_probability);
    octree.setClampingThresMax(c.clamping_max_probability);
    octree.setOccupancyThres(c.occupancy_threshold);
  }
  bool occupied(const Eigen::Vector3f& p) const {
    const octomap::OcTreeNode* node = octree.search(p.x(), p.y(), p.z());
    return node != nullptr && octree.isNodeOccupied(node);
  }
  octomap::OcTree octree;
};

ChamberMapper::ChamberMapper(ChamberMapperConfig config)
    : config_(std::move(config)), tree_(std::make_unique<Tree>(config_.octomap)) {}
ChamberMapper::~ChamberMapper() = default;
ChamberMapper::ChamberMapper(ChamberMapper&&) noexcept = default;
ChamberMapper& ChamberMapper::operator=(ChamberMapper&&) noexcept = default;

Result<ViewUpdate> ChamberMapper::addView(const DepthImage& image, const Isometry& T_base_camera,
                                          const std::vector<Obb>& known_boxes) {
  const Clock::time_point start = Clock::now();
  ViewUpdate update;
  if (!intrinsicsFinite(image.intrinsics)) return Error{"camera intrinsics are not finite"};
  if (!T_base_camera.matrix().allFinite()) return Error{"camera pose is not finite"};
  DepthImage filtered = image;
  auto flying = filterFlyingPixels(filtered, config_.depth_filter);
  if (!flying) return Error{flying.error()};
  update.flying_pixels = static_cast<size_t>(*flying);
  auto projected = backProject(filtered, T_base_camera);
  if (!projected) return Error{projected.error()};
  update.pixels_valid = projected->size();
  if (projected->empty()) {
    return Error{"the depth image has no valid pixel between " + std::to_string(config_.depth_filter.min_range_m) +
                 " and " + std::to_string(config_.depth_filter.max_range_m) + " m (" +
                 std::to_string(update.flying_pixels) + " flying pixels removed): is the camera covered or blind?"};
  }

  octomap::Pointcloud scan, known_scan;
  std::vector<Eigen::Vector3f> accepted;
  update.self_filtered = selfFilter(*projected, known_boxes, config_.self_filter_margin_m, scan, known_scan, accepted);
  update.inserted = accepted.size();
  update.filter_ms = msSince(start);

  // Fuse: rays from the camera mark their end cells occupied and the cells they pass free (a cell that is an end
  // cell of this view is never made free by it). Discretised: one ray per end cell, so the cost follows the seen
  // surface in cells, not the pixel count. Rays to self-filtered points (the floor, a wall, the arm) are free space
  // as well, up to their end cell, which is left as it was: most of what clears a moved object ends on the chamber.
  const Clock::time_point fuse_start = Clock::now();
  fuseRays(tree_->octree, T_base_camera.translation(), scan, known_scan, config_.octomap.max_range_m);
  pcl::PointCloud<pcl::PointXYZ> merged;
  merged.reserve(points_.size() + accepted.size());
  for (const Eigen::Vector3f& p : points_) {
    if (tree_->occupied(p)) {
      merged.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    } else {
      ++update.cleared;
    }
  }
  // A new point in a cell seen free more often than hit stays out until more views confirm it.
  for (const Eigen::Vector3f& p : accepted) {
    if (tree_->occupied(p)) {
      merged.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    } else {
      ++update.unconfirmed;
    }
  }
  update.octomap_ms = msSince(fuse_start);

  const Clock::time_point voxel_start = Clock::now();
  std::vector<Eigen::Vector3f> regular_points;
  if (!merged.empty()) {
    merged.width = static_cast<uint32_t>(merged.size());
    merged.height = 1;
    auto regular = voxelGridSafe(merged, config_.map_voxel_size_m);
    if (!regular) return Error{"voxel grid: " + regular.error()};
    regular_points.reserve((*regular)->size());
    for (const auto& p : **regular) regular_points.emplace_back(p.x, p.y, p.z);
  }
  points_.swap(regular_points);
  update.voxel_ms = msSince(voxel_start);

  update.map_points = points_.size();
  for (auto it = tree_->octree.begin_leafs(), end = tree_->octree.end_leafs(); it != end; ++it) {
    if (tree_->octree.isNodeOccupied(*it)) ++update.occupied_cells;
  }
  ++stats_.views;
  stats_.flying_pixels += update.flying_pixels;
  stats_.self_filtered += update.self_filtered;
  stats_.inserted += update.inserted;
  stats_.cleared += update.cleared;
  update.total_ms = msSince(start);
  return update;
}

std::vector<Eigen::Vector3d> ChamberMapper::points() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(points_.size());
  for (const Eigen::Vector3f& p : points_) out.push_back(p.cast<double>());
  return out;
}

std::vector<Eigen::Vector3d> ChamberMapper::occupiedCells(std::vector<double>* cell_sizes_m) const {
  std::vector<Eigen::Vector3d> centres;
  if (cell_sizes_m) cell_sizes_m->clear();
  for (auto it = tree_->octree.begin_leafs(), end = tree_->octree.end_leafs(); it != end; ++it) {
    if (!tree_->octree.isNodeOccupied(*it)) continue;
    centres.emplace_back(it.getX(), it.getY(), it.getZ());
    if (cell_sizes_m) cell_sizes_m->push_back(it.getSize());
  }
  return centres;
}

double ChamberMapper::occupancy(const Eigen::Vector3d& p) const {
  const octomap::OcTreeNode* node = tree_->octree.search(p.x(), p.y(), p.z());
  return node ? node->getOccupancy() : -1.0;
}

Status ChamberMapper::writeOctomap(const std::string& path) const {
  if (!tree_->octree.writeBinaryConst(path)) return Error{path + ": cannot write the OctoMap"};
  return Status::Ok();
}

std::string ChamberMapper::octomapBinary() const {
  std::ostringstream out(std::ios::binary);
  tree_->octree.writeBinaryConst(out);
  return out.str();
}

void ChamberMapper::clear() {
  tree_->octree.clear();
  points_.clear();
  stats_ = MapperStats{};
}

struct KinectSpace::Tree {
  octomap::OcTree octree{0.1};
};

KinectSpace::KinectSpace() : tree_(std::make_unique<Tree>()) {}
KinectSpace::~KinectSpace() = default;
KinectSpace::KinectSpace(KinectSpace&&) noexcept = default;
KinectSpace& KinectSpace::operator=(KinectSpace&&) noexcept = default;

Result<KinectSpace> KinectSpace::fromOctomapBinary(const std::string& bytes) {
  if (bytes.empty()) return Error{"the Kinect map is empty (no OctoMap stream)"};
  KinectSpace space;
  std::istringstream in(bytes, std::ios::binary);
  // readBinary takes the stream's own resolution and prints its complaints to stderr; a false return is the verdict.
  if (!space.tree_->octree.readBinary(in)) return Error{"the Kinect map is not an OctoMap binary stream"};
  return space;
}

bool KinectSpace::seenFree(const Eigen::Vector3d& p) const {
  const octomap::OcTreeNode* node = tree_->octree.search(p.x(), p.y(), p.z());
  return node != nullptr && !tree_->octree.isNodeOccupied(node);
}

double KinectSpace::resolution() const { return tree_->octree.getResolution(); }
size_t KinectSpace::leafCells() const { return tree_->octree.getNumLeafNodes(); }

}  // namespace leaf_probe
