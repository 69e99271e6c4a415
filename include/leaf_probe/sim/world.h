// The simulated world's truth, apart from what the pipeline believes (config/sim.yaml, section `world`): where the
// probe tip, the Kinect and the profilometer really sit on the flange, and the error sources of the real hardware
// (joint encoder offsets and noise, the controller's own Cartesian motion profile, the profilometer's start delay
// and line jitter, the Kinect's depth bias). The simulated chamber produces data from this truth only; the
// pipeline reads its calibration files (config/calibration/*.yaml) and never this section; the truth scores.
#pragma once

#include <string>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/geometry/pose.h"
#include "leaf_probe/sim/scene.h"

namespace YAML {
class Node;
}

namespace leaf_probe {

struct WorldConfig {
  /// True mounts (flange = DH frame 6). Defaults: a few mm and a few tenths of a degree off the URDF's CAD values.
  Eigen::Vector3d tip_in_flange_m{0.0884, 0.0249, 0.2513};
  Isometry T_flange_kinect = Isometry::Identity();        ///< kinect2_ir_optical_frame
  Isometry T_flange_profilometer = Isometry::Identity();  ///< profilometer_optical_frame

  /// Encoders: reported joint = true joint + offset + N(0, noise). The controller servos the reported joints to
  /// the command, so the arm really stands at command - offset.
  JointVector encoder_offset_rad = JointVector::Zero();
  double encoder_noise_rad = 2e-5;

  /// The controller's own Cartesian profile for straight moves: it accelerates with its own limit (not the one the
  /// pipeline assumes) and blends the speed changes over `controller_blend_s` (jerk limitation).
  double controller_accel_mps2 = 0.8;
  double controller_blend_s = 0.04;

  /// Profilometer: the first line is taken this long after the motion starts, every line with this jitter
  /// (the sensor reports nominal line times).
  double profilometer_start_delay_s = 0.004;
  double profilometer_jitter_s = 0.0002;
  /// Dropouts (a saturated link, a stalled driver): with this probability a sweep loses one contiguous burst of this
  /// fraction of its lines at a random place. 0 = never (the default world loses no line).
  double profilometer_dropout_probability = 0.0;
  double profilometer_dropout_fraction = 0.2;

  /// Kinect: every depth reads this much too far (time-of-flight offset).
  double kinect_depth_bias_m = 0.004;

  /// TCP calibration by hand: how far the operator leaves the tip from the calibration point (per axis, sigma).
  double tcp_touch_sigma_m = 0.0001;

  /// Days since the scene's day (0 = the scene as written). Every plant is this many days older, and every pot
  /// has been turned and moved since (sceneOnDay).
  int day = 0;
  /// Between two days a pot turns about its axis by up to +-pot_turn_deg (uniform; the turns add up over the days)
  /// and stands up to pot_shift_m (uniform over a disc) off its place in the scene (put back roughly where it was).
  double pot_turn_deg = 0.0;
  double pot_shift_m = 0.0;

  unsigned seed = 7;

  WorldConfig();
};

/// The scene on the world's day: plants aged by `day` (from their age_days, or their species' reference age) and
/// pots turned and shifted, drawn from the world seed, the day and the pot index (the same on every call). Day 0
/// returns the scene unchanged.
SceneConfig sceneOnDay(const SceneConfig& scene, const WorldConfig& world);

/// The turn (deg) and shift (m, x and y) of pot `pot` on `day`, relative to the scene.
struct PotMove {
  double turn_deg = 0.0;
  Eigen::Vector2d shift_m = Eigen::Vector2d::Zero();
};
PotMove potMoveOnDay(const WorldConfig& world, int day, size_t pot);

/// Reads the `world:` section (strict). Mounts as {xyz_m: [..], rpy_deg: [..]} (URDF convention, R = Rz Ry Rx).
Result<WorldConfig> loadWorldConfig(const YAML::Node& node, const std::string& file);

/// An exact world: the CAD mounts given, no error sources (tests and "perfect knowledge" runs).
WorldConfig perfectWorld(const Eigen::Vector3d& tip_in_flange_m, const Isometry& T_flange_kinect,
                         const Isometry& T_flange_profilometer);

}  // namespace leaf_probe
