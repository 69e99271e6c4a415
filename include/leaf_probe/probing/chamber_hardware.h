// What a probing job needs from the robot and its sensing, behind one small interface. Two implementations:
//  - LocalChamberHardware (probing/local_chamber_hardware.h): devices in this process (the simulated chamber),
//    with the pipeline's own depth processing and sweep assembly: the fast path for tests and scripts/demo;
//  - RosChamberHardware (ros/ros_chamber_hardware.h): the ur_driver action, kinect_mapper and sweep_assembler
//    services over ROS: the product, used by sim.launch (mock hardware) and bringup.launch (the real robot).
// The job cannot tell them apart.
#pragma once

#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/probing/instrument_reading.h"
#include "leaf_probe/probing/probe_spec.h"

namespace leaf_probe {

/// How a path is to be executed: a planned path (few waypoints, blended joint moves) or a dense one (the
/// straight approach and retreat, checked every few mm, to be followed closely).
enum class PathKind { kPlanned, kDense };

/// The chamber map after one more Kinect view.
struct MapView {
  std::vector<Eigen::Vector3d> map_points;  ///< the whole fused map (base_link), robot and chamber parts removed
  size_t view_points = 0;                   ///< valid points of this view
  size_t flying_pixels = 0;                 ///< removed by the flying-pixel filter
  size_t self_filtered = 0;                 ///< on the robot or the known chamber parts
  /// The mapper's OctoMap after the view, as OctoMap's binary stream (free, occupied, never seen): what space the
  /// Kinect saw free (KinectSpace). Empty when the mapper does not give it.
  std::string octomap_binary;
};

/// One assembled profilometer sweep.
struct SweepScan {
  std::vector<Eigen::Vector3f> points;  ///< base_link, cropped, not yet voxelised across sweeps
  size_t lines = 0;
  size_t missing_lines = 0;  ///< lines of the sweep that never arrived (or could not be placed)
  /// Where lines were placed (scanner origins, base_link); the rest of the sweep observed nothing.
  std::vector<CoveredStretch> covered;
  /// The period the lines came at (the sensor's, or the measured delivery period of a driver that stamps on arrival);
  /// 0: not known.
  double line_period_s = 0.0;
  std::vector<std::string> warnings;
};

class ChamberHardware {
 public:
  virtual ~ChamberHardware() = default;

  /// Current (measured) joint positions of the arm.
  virtual JointVector joints() const = 0;
  /// Executes a checked joint path whose first waypoint is the current joints; fails on a protective stop, a
  /// dropped connection or a path that does not start where the arm is.
  virtual Status executePath(const std::vector<JointVector>& path, PathKind kind) = 0;
  /// Starts the chamber map anew: a job's map holds only its own views (yesterday's leaves are not today's
  /// obstacles), never whatever the mapper still holds from an earlier job.
  virtual Status newMap() = 0;
  /// Takes one Kinect view at the current pose and fuses it into the chamber map.
  virtual Result<MapView> captureView() = 0;
  /// Moves the flange along the straight sweep (from the current pose, which is motion.T_base_flange_start)
  /// while the profilometer records, and assembles the lines inside `crop` into base_link. An empty scan (the
  /// line saw nothing inside the crop) is an error naming why.
  virtual Result<SweepScan> sweep(const SweepMotion& motion, const CropBox& crop) = 0;
  /// Holds the probing pose for `spec.dwell_s`, then takes the instrument's reading (an instrument that only fires
  /// gives a reading with its name and no data). A failed reading (timeout, malformed answer, no leaf) is an error;
  /// a cancelled job is ErrorCode::kCancelled.
  virtual Result<InstrumentReading> measure(const ProbeSpec& spec, const ReadingRequest& request) = 0;
  /// Stops the arm at once and makes every later call fail (a cancelled job). Thread-safe: called from another
  /// thread while a call is under way.
  virtual void abort() = 0;
};

}  // namespace leaf_probe
