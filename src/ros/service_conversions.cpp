#include "leaf_probe/ros/service_conversions.h"

#include <pcl_conversions/pcl_conversions.h>

#include "leaf_probe/ros/conversions.h"

namespace leaf_probe {

namespace {

using PlanResponse = leaf_probe::PlanPath::Response;

uint8_t toRos(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSuccess:
      return PlanResponse::SUCCESS;
    case PlanStatus::kInvalidInput:
      return PlanResponse::INVALID_INPUT;
    case PlanStatus::kStartInCollision:
      return PlanResponse::START_IN_COLLISION;
    case PlanStatus::kGoalInCollision:
      return PlanResponse::GOAL_IN_COLLISION;
    case PlanStatus::kStartNotConnected:
      return PlanResponse::START_NOT_CONNECTED;
    case PlanStatus::kGoalNotConnected:
      return PlanResponse::GOAL_NOT_CONNECTED;
    case PlanStatus::kNoPath:
      return PlanResponse::NO_PATH;
    case PlanStatus::kPlannerUnavailable:  // only the job's client side says this; the node never answers it
      return PlanResponse::INVALID_INPUT;
  }
  return PlanResponse::INVALID_INPUT;
}

Result<PlanStatus> planStatusFromRos(uint8_t status) {
  for (PlanStatus s :
       {PlanStatus::kSuccess, PlanStatus::kInvalidInput, PlanStatus::kStartInCollision, PlanStatus::kGoalInCollision,
        PlanStatus::kStartNotConnected, PlanStatus::kGoalNotConnected, PlanStatus::kNoPath}) {
    if (toRos(s) == status) return s;
  }
  return Error{"unknown plan status " + std::to_string(status)};
}

}  // namespace

void toRos(const PlanResult& r, PlanResponse& res) {
  res.success = r.ok();
  res.status = toRos(r.status);
  res.message = r.message;
  res.path.clear();
  for (const JointVector& q : r.path) res.path.push_back(toRos(q));
  res.times.connect_ms = r.connect_ms;
  res.times.search_ms = r.search_ms;
  res.times.smoothing_ms = r.smoothing_ms;
  res.times.total_ms = r.total_ms;
  res.direct = r.direct;
  res.retreat_waypoints = static_cast<uint8_t>(r.retreat_waypoints);
  res.roadmap_waypoints = r.roadmap_waypoints;
  res.edge_checks = r.edge_checks;
}

Result<PlanResult> fromRos(const PlanResponse& res) {
  if (res.status == PlanResponse::STALE_OCCUPANCY) return Error{"stale occupancy: " + res.message};
  auto status = planStatusFromRos(res.status);
  if (!status) return Error{status.error()};
  if (res.success != (*status == PlanStatus::kSuccess)) {
    return Error{"inconsistent answer: success " + std::to_string(res.success) + " with status " +
                 std::string(toString(*status))};
  }
  PlanResult r;
  r.status = *status;
  r.message = res.message;
  for (size_t i = 0; i < res.path.size(); ++i) {
    auto q = fromRos(res.path[i]);
    if (!q) return Error{"path waypoint " + std::to_string(i) + ": " + q.error()};
    r.path.push_back(*q);
  }
  if (res.retreat_waypoints > 2) {
    return Error{"retreat_waypoints " + std::to_string(res.retreat_waypoints) + " (a path has two ends)"};
  }
  r.direct = res.direct;
  r.retreat_waypoints = res.retreat_waypoints;
  r.roadmap_waypoints = res.roadmap_waypoints;
  r.edge_checks = res.edge_checks;
  r.connect_ms = res.times.connect_ms;
  r.search_ms = res.times.search_ms;
  r.smoothing_ms = res.times.smoothing_ms;
  r.total_ms = res.times.total_ms;
  return r;
}

void toRos(const LeafSegmentation& s, uint32_t plant_id, leaf_probe::SegmentLeaves::Response& res) {
  res.success = true;
  res.runtime_ms = s.timings.total_ms;
  res.segments.clear();
  for (const LeafSegmentInfo& info : s.segments) {
    leaf_probe::LeafSegment msg;
    msg.plant_id = plant_id;
    msg.id = info.id;
    msg.points = static_cast<uint32_t>(info.points);
    msg.area_m2 = info.area_m2;
    msg.centroid = toRosPoint(info.centroid);
    msg.length_m = info.length_m;
    msg.width_m = info.width_m;
    msg.elongation = info.elongation;
    msg.indices.assign(info.indices.begin(), info.indices.end());
    res.segments.push_back(std::move(msg));
  }
  res.candidates.clear();
  for (const ProbeTarget& c : s.candidates) {
    leaf_probe::ProbeCandidate msg;
    msg.plant_id = plant_id;
    msg.segment_id = c.segment;
    msg.position = toRosPoint(c.position);
    msg.normal = toRosVector(c.normal);
    msg.rms_m = c.rms_m;
    msg.supervoxel_points = c.supervoxel_points;
    msg.patch_radius_m = c.patch_radius_m;
    msg.patch_rms_m = c.patch_rms_m;
    msg.patch_curvature_per_m = c.patch_curvature_per_m;
    msg.edge_distance_m = c.edge_distance_m;
    msg.score = c.score;
    res.candidates.push_back(msg);
  }
  if (s.cloud) {
    pcl::toROSMsg(*s.cloud, res.voxel_cloud);
  } else {
    res.voxel_cloud = sensor_msgs::PointCloud2();
  }
  res.labels.assign(s.labels.begin(), s.labels.end());
  leaf_probe::SegmentationDetails& d = res.details;
  d.preprocess_ms = s.timings.preprocess_ms;
  d.neighbours_ms = s.timings.neighbours_ms;
  d.normals_ms = s.timings.normals_ms;
  d.region_growing_ms = s.timings.region_growing_ms;
  d.supervoxels_ms = s.timings.supervoxels_ms;
  d.total_ms = s.timings.total_ms;
  d.rejected_clusters_size = s.rejected_clusters_size;
  d.rejected_clusters_position = s.rejected_clusters_position;
  d.rejected_clusters_shape = s.rejected_clusters_shape;
  d.rejected_clusters_soil = s.rejected_clusters_soil;
  d.rejected_small_or_rough_supervoxel = s.rejected_candidates.small_or_rough_supervoxel;
  d.rejected_near_edge = s.rejected_candidates.near_edge;
  d.rejected_rough_patch = s.rejected_candidates.rough_patch;
  d.rejected_curved_patch = s.rejected_candidates.curved_patch;
  d.rejected_tilted = s.rejected_candidates.tilted;
  d.soil_found = s.figures.soil_found;
  d.soil_height_m = s.figures.soil_height_m;
  d.spacing_m = s.figures.spacing_m;
  d.noise_m = s.figures.noise_m;
  d.figure_samples = s.figures.samples;
  d.auto_resolution = s.parameters.auto_resolution;
  d.voxel_size_m = s.parameters.voxel_size_m;
  d.normal_neighbours = s.parameters.normal_neighbours;
  d.rg_neighbours = s.parameters.rg_neighbours;
  d.min_cluster_points = s.parameters.min_cluster_points;
  d.max_cluster_points = s.parameters.max_cluster_points;
  d.sv_voxel_resolution_m = s.parameters.sv_voxel_resolution_m;
  d.sv_seed_resolution_m = s.parameters.sv_seed_resolution_m;
  d.sv_min_points = s.parameters.sv_min_points;
  d.max_plane_rms_m = s.parameters.max_plane_rms_m;
  d.patch_radius_m = s.parameters.patch_radius_m;
  d.empty_reason = s.empty_reason;
  d.warnings = s.warnings;
}

Result<LeafSegmentation> fromRos(const leaf_probe::SegmentLeaves::Response& res) {
  if (!res.success) return Error{res.message};
  LeafSegmentation s;
  s.cloud.reset(new pcl::PointCloud<pcl::PointXYZ>);
  if (res.voxel_cloud.width * res.voxel_cloud.height > 0) {
    int xyz = 0;
    for (const auto& f : res.voxel_cloud.fields) xyz += f.name == "x" || f.name == "y" || f.name == "z";
    if (xyz != 3) return Error{"the voxelised cloud has no x/y/z fields"};
    pcl::fromROSMsg(res.voxel_cloud, *s.cloud);
  }
  const size_t n = s.cloud->size();
  if (res.labels.size() != n) {
    return Error{std::to_string(res.labels.size()) + " labels for " + std::to_string(n) + " points"};
  }
  s.labels.assign(res.labels.begin(), res.labels.end());
  for (const leaf_probe::LeafSegment& msg : res.segments) {
    LeafSegmentInfo info;
    info.id = msg.id;
    info.points = msg.points;
    info.area_m2 = msg.area_m2;
    info.centroid = fromRos(msg.centroid);
    info.length_m = msg.length_m;
    info.width_m = msg.width_m;
    info.elongation = msg.elongation;
    for (const int32_t i : msg.indices) {
      if (i < 0 || static_cast<size_t>(i) >= n) {
        return Error{"segment " + std::to_string(msg.id) + ": index " + std::to_string(i) + " outside the cloud"};
      }
    }
    info.indices.assign(msg.indices.begin(), msg.indices.end());
    s.segments.push_back(std::move(info));
  }
  for (const leaf_probe::ProbeCandidate& msg : res.candidates) {
    ProbeTarget c;
    c.segment = msg.segment_id;
    c.position = fromRos(msg.position);
    c.normal = fromRos(msg.normal);
    c.rms_m = msg.rms_m;
    c.supervoxel_points = msg.supervoxel_points;
    c.patch_radius_m = msg.patch_radius_m;
    c.patch_rms_m = msg.patch_rms_m;
    c.patch_curvature_per_m = msg.patch_curvature_per_m;
    c.edge_distance_m = msg.edge_distance_m;
    c.score = msg.score;
    s.candidates.push_back(c);
  }
  const leaf_probe::SegmentationDetails& d = res.details;
  s.timings.preprocess_ms = d.preprocess_ms;
  s.timings.neighbours_ms = d.neighbours_ms;
  s.timings.normals_ms = d.normals_ms;
  s.timings.region_growing_ms = d.region_growing_ms;
  s.timings.supervoxels_ms = d.supervoxels_ms;
  s.timings.total_ms = d.total_ms;
  s.rejected_clusters_size = d.rejected_clusters_size;
  s.rejected_clusters_position = d.rejected_clusters_position;
  s.rejected_clusters_shape = d.rejected_clusters_shape;
  s.rejected_clusters_soil = d.rejected_clusters_soil;
  s.rejected_candidates.small_or_rough_supervoxel = d.rejected_small_or_rough_supervoxel;
  s.rejected_candidates.near_edge = d.rejected_near_edge;
  s.rejected_candidates.rough_patch = d.rejected_rough_patch;
  s.rejected_candidates.curved_patch = d.rejected_curved_patch;
  s.rejected_candidates.tilted = d.rejected_tilted;
  s.figures.soil_found = d.soil_found;
  s.figures.soil_height_m = d.soil_height_m;
  s.figures.spacing_m = d.spacing_m;
  s.figures.noise_m = d.noise_m;
  s.figures.samples = d.figure_samples;
  s.parameters.auto_resolution = d.auto_resolution;
  s.parameters.voxel_size_m = d.voxel_size_m;
  s.parameters.normal_neighbours = d.normal_neighbours;
  s.parameters.rg_neighbours = d.rg_neighbours;
  s.parameters.min_cluster_points = d.min_cluster_points;
  s.parameters.max_cluster_points = d.max_cluster_points;
  s.parameters.sv_voxel_resolution_m = d.sv_voxel_resolution_m;
  s.parameters.sv_seed_resolution_m = d.sv_seed_resolution_m;
  s.parameters.sv_min_points = d.sv_min_points;
  s.parameters.max_plane_rms_m = d.max_plane_rms_m;
  s.parameters.patch_radius_m = d.patch_radius_m;
  s.empty_reason = d.empty_reason;
  s.warnings = d.warnings;
  return s;
}

std::vector<double> toRosXyz(const std::vector<Eigen::Vector3d>& points) {
  std::vector<double> xyz;
  xyz.reserve(3 * points.size());
  for (const Eigen::Vector3d& p : points) xyz.insert(xyz.end(), {p.x(), p.y(), p.z()});
  return xyz;
}

Result<std::vector<Eigen::Vector3d>> fromRosXyz(const std::vector<double>& xyz) {
  if (xyz.size() % 3 != 0) return Error{std::to_string(xyz.size()) + " coordinates is not a whole number of points"};
  std::vector<Eigen::Vector3d> points(xyz.size() / 3);
  for (size_t i = 0; i < points.size(); ++i) points[i] = Eigen::Vector3d(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  return points;
}

}  // namespace leaf_probe
