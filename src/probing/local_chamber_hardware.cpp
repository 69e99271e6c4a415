#include "leaf_probe/probing/local_chamber_hardware.h"

#include <algorithm>

namespace leaf_probe {

LocalChamberHardware::LocalChamberHardware(ChamberDevices& devices, const ArmModel& arm,
                                           const LocalMappingConfig& mapping, const SweepAssembler& assembler)
    : devices_(devices), arm_(arm), mapping_(mapping), assembler_(assembler) {}

namespace {
Error cancelled() { return Error{"the job was cancelled"}; }
}  // namespace

Status LocalChamberHardware::executePath(const std::vector<JointVector>& path, PathKind /*kind*/) {
  if (aborted_) return cancelled();
  return devices_.executePath(path);
}

Status LocalChamberHardware::measure(const ProbeSpec& spec) {
  if (aborted_) return cancelled();
  return devices_.measure(spec);
}

Result<MapView> LocalChamberHardware::captureView() {
  if (aborted_) return cancelled();
  auto capture = devices_.captureDepth();
  if (!capture) return Error{capture.error()};
  MapView view;
  auto flying = filterFlyingPixels(capture->image, mapping_.depth_filter);
  if (!flying) return Error{"depth image: " + flying.error()};
  view.flying_pixels = *flying;
  // The pipeline's belief of where the camera was: forward kinematics of the reported joints times the calibrated
  // mount.
  const Isometry T_base_camera = kinematics_.forward(capture->q) * mapping_.T_flange_camera;
  auto points = backProject(capture->image, T_base_camera);
  if (!points) return Error{"depth image: " + points.error()};
  view.view_points = points->size();
  // Self-filter: points on the robot or the known chamber parts are not obstacles (they are in the model).
  std::vector<Obb> known = arm_.fixedBoxes();
  std::vector<Obb> moving;
  arm_.boxesInBase(capture->q, moving);
  known.insert(known.end(), moving.begin(), moving.end());
  pcl::PointCloud<pcl::PointXYZ> merged;
  merged.reserve(map_.size() + points->size());
  for (const Eigen::Vector3d& p : map_) merged.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  for (const auto& p : *points) {
    const Eigen::Vector3d q = p.cast<double>();
    if (std::any_of(known.begin(), known.end(),
                    [&](const Obb& box) { return box.contains(q, mapping_.self_filter_margin_m); })) {
      ++view.self_filtered;
      continue;
    }
    merged.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  }
  auto regular = voxelGridSafe(merged, mapping_.voxel_size_m);
  if (!regular) return Error{"voxel grid: " + regular.error()};
  map_.clear();
  map_.reserve((*regular)->size());
  for (const auto& p : **regular) map_.emplace_back(p.x, p.y, p.z);
  view.map_points = map_;
  return view;
}

Result<SweepScan> LocalChamberHardware::sweep(const SweepMotion& motion, const CropBox& crop) {
  if (aborted_) return cancelled();
  auto profiles = devices_.sweep(motion);
  if (!profiles) return Error{profiles.error()};
  SweepScan scan;
  auto assembled = assembler_.assemble(*profiles, motion, crop);
  if (!assembled) {
    // A pass over a gap between leaves may see nothing inside the crop: an empty scan, not a failure.
    scan.warnings.push_back(assembled.error());
    return scan;
  }
  scan.lines = assembled->lines_used;
  scan.warnings = assembled->warnings;
  scan.points.reserve(assembled->cloud->size());
  for (const auto& p : *assembled->cloud) scan.points.emplace_back(p.x, p.y, p.z);
  return scan;
}

}  // namespace leaf_probe
