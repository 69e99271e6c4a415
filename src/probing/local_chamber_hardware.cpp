#include "leaf_probe/probing/local_chamber_hardware.h"

#include <algorithm>

namespace leaf_probe {

LocalChamberHardware::LocalChamberHardware(ChamberDevices& devices, const ArmModel& arm,
                                           const LocalMappingConfig& mapping, const SweepAssembler& assembler)
    : devices_(devices), arm_(arm), mapping_(mapping), assembler_(assembler), mapper_(mapping.mapper) {}

namespace {
Error cancelled() { return Error{"the job was cancelled", ErrorCode::kCancelled}; }
}  // namespace

Status LocalChamberHardware::executePath(const std::vector<JointVector>& path, PathKind /*kind*/) {
  if (aborted_) return cancelled();
  return devices_.executePath(path);
}

Result<InstrumentReading> LocalChamberHardware::measure(const ProbeSpec& spec, const ReadingRequest& request) {
  if (aborted_) return cancelled();
  return devices_.measure(spec, request);
}

Result<MapView> LocalChamberHardware::captureView() {
  if (aborted_) return cancelled();
  auto capture = devices_.captureDepth();
  if (!capture) return Error{capture.error()};
  // The pipeline's belief of where the camera was: forward kinematics of the reported joints times the calibrated
  // mount. Points on the robot (at those joints) or the known chamber parts are not obstacles: they are in the model.
  const Isometry T_base_camera = kinematics_.forward(capture->q) * mapping_.T_flange_camera;
  std::vector<Obb> known = arm_.fixedBoxes();
  std::vector<Obb> moving;
  arm_.boxesInBase(capture->q, moving);
  known.insert(known.end(), moving.begin(), moving.end());
  auto update = mapper_.addView(capture->image, T_base_camera, known);
  if (!update) return Error{"depth image: " + update.error()};
  MapView view;
  view.map_points = mapper_.points();
  view.view_points = update->pixels_valid;
  view.flying_pixels = update->flying_pixels;
  view.self_filtered = update->self_filtered;
  view.octomap_binary = mapper_.octomapBinary();
  return view;
}

Result<SweepScan> LocalChamberHardware::sweep(const SweepMotion& motion, const CropBox& crop) {
  if (aborted_) return cancelled();
  auto profiles = devices_.sweep(motion);
  if (!profiles) return Error{profiles.error()};
  SweepScan scan;
  Result<AssembledSweep> assembled = Error{"not assembled"};
  if (assembler_.placement() == SweepPlacement::kMeasuredPoses) {
    // The flange poses the reported joints give (the pipeline's kinematics), as sweep_assembler does from
    // joint_states over ROS.
    const std::vector<StampedJoints> states = devices_.sweepJointStates();
    if (states.empty()) return Error{"measured_poses placement: the devices reported no joint states during the sweep"};
    std::vector<StampedPose> poses;
    poses.reserve(states.size());
    for (const StampedJoints& state : states) poses.push_back({state.stamp_s, kinematics_.forward(state.q)});
    assembled = assembler_.assemble(*profiles, poses, crop);
  } else {
    assembled = assembler_.assemble(*profiles, motion, crop);
  }
  if (!assembled) {
    // No line could be placed (none arrived, or none inside the measured poses): nothing observed, nothing covered.
    scan.warnings.push_back(assembled.error());
    return scan;
  }
  scan.lines = assembled->lines_used;
  scan.missing_lines = assembled->missing_lines;
  scan.line_period_s = 1.0 / assembler_.config().scan_rate_hz;
  scan.covered = assembled->covered;
  scan.warnings = assembled->warnings;
  scan.points.reserve(assembled->cloud->size());
  for (const auto& p : *assembled->cloud) scan.points.emplace_back(p.x, p.y, p.z);
  return scan;
}

}  // namespace leaf_probe
