#include "leaf_probe/sim/simulated_chamber.h"

#include <chrono>

#include <algorithm>
#include <cmath>
#include <string>

namespace leaf_probe {

namespace {
// A controller accepts a path whose first waypoint is within this of where its encoders say the arm is.
constexpr double kPathStartToleranceRad = 1e-3;
constexpr double kPoseToleranceM = 1e-6;
constexpr double kJointStateRateHz = 125.0;  // the UR controller's real-time state stream
// The world's joint-space profile for timing (UR10 movej defaults).
constexpr double kJointSpeedRadps = 1.0;
constexpr double kJointAccelRadps2 = 1.4;
// Moving-average quadrature points of the controller's blend.
constexpr int kBlendSamples = 24;
// IR image of the target: intensities and noise (8 bit).
constexpr double kIrBlack = 25.0, kIrWhite = 210.0, kIrBackground = 70.0, kIrNoise = 2.0;
constexpr int kIrSupersampling = 3;

double trapezoidDisplacement(double length_m, double v, double a, double t, double* duration) {
  double t_acc = v / a;
  double d_acc = 0.5 * a * t_acc * t_acc;
  double v_peak = v;
  if (2.0 * d_acc > length_m) {  // triangular: never reaches the commanded speed
    t_acc = std::sqrt(length_m / a);
    v_peak = a * t_acc;
    d_acc = 0.5 * length_m;
  }
  const double t_cruise = (length_m - 2.0 * d_acc) / v_peak;
  const double total = 2.0 * t_acc + t_cruise;
  if (duration) *duration = total;
  if (t <= 0.0) return 0.0;
  if (t < t_acc) return 0.5 * a * t * t;
  if (t < t_acc + t_cruise) return d_acc + v_peak * (t - t_acc);
  if (t < total) {
    const double r = total - t;
    return length_m - 0.5 * a * r * r;
  }
  return length_m;
}

double jointMoveTime(double distance_rad) {
  const double t_acc = kJointSpeedRadps / kJointAccelRadps2;
  const double d_acc = 0.5 * kJointAccelRadps2 * t_acc * t_acc;
  if (2.0 * d_acc > distance_rad) return 2.0 * std::sqrt(distance_rad / kJointAccelRadps2);
  return 2.0 * t_acc + (distance_rad - 2.0 * d_acc) / kJointSpeedRadps;
}

}  // namespace

double controllerDisplacement(double length_m, double speed_mps, double accel_mps2, double blend_s, double t_s,
                              double* duration_s) {
  double trapezoid_s = 0.0;
  trapezoidDisplacement(length_m, speed_mps, accel_mps2, 0.0, &trapezoid_s);
  if (duration_s) *duration_s = trapezoid_s + blend_s;
  if (blend_s <= 0.0) return trapezoidDisplacement(length_m, speed_mps, accel_mps2, t_s, nullptr);
  if (t_s <= 0.0) return 0.0;
  if (t_s >= trapezoid_s + blend_s) return length_m;
  // Moving average of the trapezoid over the blend window (midpoint rule): a jerk-limited S-curve.
  double sum = 0.0;
  for (int k = 0; k < kBlendSamples; ++k) {
    const double tau = t_s - blend_s * (k + 0.5) / kBlendSamples;
    sum += trapezoidDisplacement(length_m, speed_mps, accel_mps2, tau, nullptr);
  }
  return sum / kBlendSamples;
}

Result<std::unique_ptr<SimulatedChamber>> SimulatedChamber::create(const Scene& scene, const SensingUnitFrames& belief,
                                                                   const WorldConfig& world, const KinectConfig& kinect,
                                                                   const ProfilometerConfig& profilometer,
                                                                   const JointVector& start,
                                                                   const JointLimits& limits) {
  if (!start.allFinite() || !limits.contains(start)) return Error{"start configuration is outside the joint limits"};
  if (!world.T_flange_kinect.matrix().allFinite() || !world.T_flange_profilometer.matrix().allFinite() ||
      !world.tip_in_flange_m.allFinite()) {
    return Error{"world: the true mounts are not finite"};
  }
  auto caster = RayCaster::create(scene.mesh);
  if (!caster) return Error{"ray caster: " + caster.error()};
  return std::unique_ptr<SimulatedChamber>(
      new SimulatedChamber(belief, world, limits, start, std::move(*caster), kinect, profilometer));
}

SimulatedChamber::SimulatedChamber(const SensingUnitFrames& belief, const WorldConfig& world, const JointLimits& limits,
                                   const JointVector& start, std::unique_ptr<RayCaster> caster,
                                   const KinectConfig& kinect, const ProfilometerConfig& profilometer)
    : belief_(belief),
      world_(world),
      limits_(limits),
      q_cmd_(start),
      caster_(std::move(caster)),
      kinect_(kinect, *caster_),
      profilometer_(profilometer, *caster_),
      rng_(world.seed) {
  kinect_.setDepthBias(world.kinect_depth_bias_m);
}

JointVector SimulatedChamber::joints() const {
  JointVector q = q_cmd_;  // the encoders read the command they were servoed to, plus noise
  if (world_.encoder_noise_rad > 0.0) {
    std::normal_distribution<double> noise(0.0, world_.encoder_noise_rad);
    for (int i = 0; i < kNumJoints; ++i) q(i) += noise(rng_);
  }
  return q;
}

Status SimulatedChamber::executePath(const std::vector<JointVector>& path) {
  if (path.empty()) return Error{"empty path"};
  if ((path.front() - q_cmd_).cwiseAbs().maxCoeff() > kPathStartToleranceRad) {
    return Error{"path does not start at the current joint positions"};
  }
  for (const JointVector& q : path) {
    if (!q.allFinite() || !limits_.contains(q)) return Error{"path leaves the joint limits"};
  }
  JointVector previous = q_cmd_;
  for (const JointVector& q : path) {
    const double t = jointMoveTime((q - previous).cwiseAbs().maxCoeff());
    stats_.motion_time_s += t;
    clock_s_ += t;
    previous = q;
  }
  q_cmd_ = path.back();
  ++stats_.paths_executed;
  return Status::Ok();
}

Result<DepthCapture> SimulatedChamber::captureDepth() {
  DepthCapture capture;
  // What the encoders report (the pipeline turns it into a camera pose with its calibration) ...
  capture.q = joints();
  // ... and what the camera really sees.
  DepthFrame frame = kinect_.render(trueFlange() * world_.T_flange_kinect);
  const PinholeIntrinsics k = kinect_.intrinsics();
  capture.image.intrinsics = k;
  if (frame.depth_mm.type() != CV_16UC1 || frame.depth_mm.rows != k.height_px || frame.depth_mm.cols != k.width_px) {
    return Error{"simulated Kinect returned an image of the wrong size or type"};
  }
  capture.image.depth_mm.assign(frame.depth_mm.begin<uint16_t>(), frame.depth_mm.end<uint16_t>());
  ++stats_.depth_frames;
  return capture;
}

ScanProfile SimulatedChamber::scanAt(const Isometry& T_base_flange_true, int64_t index, double stamp_s) {
  ProfileLine line = profilometer_.scan(T_base_flange_true * world_.T_flange_profilometer);
  ScanProfile profile;
  profile.line_index = index;
  profile.stamp_s = stamp_s;
  profile.points = std::move(line.points);
  return profile;
}

Result<std::vector<ScanProfile>> SimulatedChamber::sweep(const SweepMotion& motion) {
  const Isometry T_cmd_start = kinematics_.forward(q_cmd_);
  if ((T_cmd_start.matrix() - motion.T_base_flange_start.matrix()).cwiseAbs().maxCoeff() > kPoseToleranceM) {
    return Error{"sweep must start at the current flange pose"};
  }
  if (!(motion.length_m > 0.0) || !(motion.speed_mps > 0.0)) return Error{"sweep length and speed must be positive"};
  const Eigen::Vector3d direction = motion.direction_base.normalized();
  double duration_s = 0.0;
  controllerDisplacement(motion.length_m, motion.speed_mps, world_.controller_accel_mps2, world_.controller_blend_s,
                         0.0, &duration_s);
  // The controller tracks its straight line in joint space (its own kinematic model), the encoders' offsets put
  // the real arm elsewhere; the profilometer starts late and jitters, and reports nominal line times.
  std::normal_distribution<double> jitter(0.0, 1.0);
  const double period_s = profilometer_.linePeriodS();
  std::vector<ScanProfile> profiles;
  JointVector q_branch = q_cmd_;
  for (int64_t n = 0;; ++n) {
    const double t_nominal = n * period_s;
    const double t_true = world_.profilometer_start_delay_s + t_nominal + world_.profilometer_jitter_s * jitter(rng_);
    if (t_nominal > duration_s) break;
    const double s = controllerDisplacement(motion.length_m, motion.speed_mps, world_.controller_accel_mps2,
                                            world_.controller_blend_s, t_true);
    Isometry T_cmd = T_cmd_start;
    T_cmd.pretranslate(s * direction);
    auto solutions = kinematics_.inverse(T_cmd, limits_);
    if (!solutions) return Error{"sweep leaves the workspace " + std::to_string(s) + " m along: " + solutions.error()};
    q_branch = *nearestSolution(*solutions, q_branch);
    const Isometry T_true = kinematics_.forward(q_branch - world_.encoder_offset_rad);
    profiles.push_back(scanAt(T_true, n, clock_s_ + t_nominal));
  }
  // What the driver publishes meanwhile: the reported joints (the command the encoders are servoed to, plus their
  // noise) at the controller's state rate, stamped on the same clock as the lines' nominal stamps.
  sweep_joint_states_.clear();
  std::normal_distribution<double> encoder(0.0, 1.0);
  JointVector q_state = q_cmd_;
  for (int64_t k = 0;; ++k) {
    const double t = k / kJointStateRateHz;
    const double s = controllerDisplacement(motion.length_m, motion.speed_mps, world_.controller_accel_mps2,
                                            world_.controller_blend_s, std::min(t, duration_s));
    Isometry T_cmd = T_cmd_start;
    T_cmd.pretranslate(s * direction);
    auto solutions = kinematics_.inverse(T_cmd, limits_);
    if (!solutions) break;
    q_state = *nearestSolution(*solutions, q_state);
    StampedJoints state;
    state.stamp_s = clock_s_ + t;
    state.q = q_state;
    for (int i = 0; i < kNumJoints; ++i) state.q(i) += world_.encoder_noise_rad * encoder(rng_);
    sweep_joint_states_.push_back(state);
    if (t >= duration_s) break;
  }
  // A dropout: a burst of lines never arrives (the random draws only when dropouts are on, so that the default world's
  // noise stays the same).
  if (world_.profilometer_dropout_probability > 0.0 && profiles.size() > 2 &&
      std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < world_.profilometer_dropout_probability) {
    const size_t burst = std::min(
        profiles.size() - 2, static_cast<size_t>(std::llround(world_.profilometer_dropout_fraction * profiles.size())));
    const size_t first = 1 + std::uniform_int_distribution<size_t>(0, profiles.size() - 2 - burst)(rng_);
    profiles.erase(profiles.begin() + static_cast<std::ptrdiff_t>(first),
                   profiles.begin() + static_cast<std::ptrdiff_t>(first + burst));
  }
  stats_.profile_lines += profiles.size();
  stats_.motion_time_s += duration_s;
  clock_s_ += duration_s;
  // The arm ends at the far end of the line, on the IK branch it started on.
  Isometry T_end = T_cmd_start;
  T_end.pretranslate(motion.length_m * direction);
  auto solutions = kinematics_.inverse(T_end, limits_);
  if (!solutions) return Error{"sweep end is unreachable: " + solutions.error()};
  q_cmd_ = *nearestSolution(*solutions, q_branch);
  return profiles;
}

Result<InstrumentReading> SimulatedChamber::measure(const ProbeSpec& spec, const ReadingRequest& /*request*/) {
  stats_.measure_time_s += spec.dwell_s;
  clock_s_ += spec.dwell_s;
  TrueMeasurement m;
  m.T_base_flange = trueFlange();
  m.tip_m = m.T_base_flange * world_.tip_in_flange_m;
  last_measurement_ = m;
  // Readings carry the lab's clock (UTC), like a real instrument's; the simulated clock is for the arm.
  const double now_unix_s = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  if (!instrument_) {
    InstrumentReading none;
    none.instrument = "none";
    none.stamp_unix_s = now_unix_s;
    return none;
  }
  // The true leaf under the true tip, whatever the pipeline believed (the probe axis is the flange's z).
  const Eigen::Vector3d axis = m.T_base_flange.linear().col(2);
  auto leaf = instrument_->leafUnderTip(m.tip_m, axis, spec.standoff_m);
  if (!leaf) return Error{leaf.error()};
  const double age_days = leaf_age_days_ ? leaf_age_days_(leaf->label_name) : 0.0;
  return instrument_->measure(m.tip_m, axis, spec.standoff_m, age_days, now_unix_s,
                              world_.seed * 7919u + measurements_++);
}

Result<ScanProfile> SimulatedChamber::profileAtRest() {
  ScanProfile profile = scanAt(trueFlange(), 0, clock_s_);
  ++stats_.profile_lines;
  return profile;
}

Status SimulatedChamber::jogTipTo(const Eigen::Vector3d& point_base, const Eigen::Matrix3d& R_base_flange) {
  if (!point_base.allFinite() || !R_base_flange.allFinite()) return Error{"jog target is not finite"};
  std::normal_distribution<double> touch(0.0, world_.tcp_touch_sigma_m);
  const Eigen::Vector3d miss(touch(rng_), touch(rng_), touch(rng_));
  Isometry T_true = Isometry::Identity();
  T_true.linear() = R_base_flange;
  T_true.translation() = point_base + miss - R_base_flange * world_.tip_in_flange_m;
  auto solutions = kinematics_.inverse(T_true, limits_);
  if (!solutions) return Error{"jog target is unreachable: " + solutions.error()};
  const JointVector q_cmd = *nearestSolution(*solutions, trueJoints()) + world_.encoder_offset_rad;
  if (!limits_.contains(q_cmd)) return Error{"jog target is outside the joint limits"};
  stats_.motion_time_s += jointMoveTime((q_cmd - q_cmd_).cwiseAbs().maxCoeff());
  q_cmd_ = q_cmd;
  return Status::Ok();
}

Result<cv::Mat> SimulatedChamber::captureIntensity() {
  return renderIntensity(kinect_, trueFlange() * world_.T_flange_kinect, target_, rng_);
}

cv::Mat renderIntensity(const KinectModel& kinect, const Isometry& T_base_camera,
                        const std::optional<ChessboardTarget>& target, std::mt19937& rng) {
  cv::Mat depth_m;
  const DepthFrame truth = kinect.renderTrue(T_base_camera, depth_m);
  const PinholeIntrinsics k = kinect.intrinsics();
  cv::Mat image(k.height_px, k.width_px, CV_8UC1);
  std::normal_distribution<double> noise(0.0, kIrNoise);
  const Isometry T_target_camera =
      target ? Isometry(target->T_base_target.inverse() * T_base_camera) : Isometry::Identity();
  for (int v = 0; v < k.height_px; ++v) {
    for (int u = 0; u < k.width_px; ++u) {
      double value = kIrBackground;
      if (target && truth.labels.at<int>(v, u) == static_cast<int>(target->label)) {
        const ChessboardTarget& t = *target;
        double sum = 0.0;
        for (int a = 0; a < kIrSupersampling; ++a) {
          for (int b = 0; b < kIrSupersampling; ++b) {
            const Eigen::Vector3d ray((u - 0.5 + (a + 0.5) / kIrSupersampling - k.cx) / k.fx,
                                      (v - 0.5 + (b + 0.5) / kIrSupersampling - k.cy) / k.fy, 1.0);
            const Eigen::Vector3d o = T_target_camera.translation();
            const Eigen::Vector3d d = T_target_camera.linear() * ray;
            double sample = kIrBackground;
            if (std::abs(d.z()) > 1e-12) {
              const double s = -o.z() / d.z();
              const Eigen::Vector3d p = o + s * d;
              const double x = p.x() / t.square_m, y = p.y() / t.square_m;
              const bool on_squares = x >= -1.0 && y >= -1.0 && x < t.inner_cols && y < t.inner_rows;
              const bool on_board = x >= -2.0 && y >= -2.0 && x < t.inner_cols + 1.0 && y < t.inner_rows + 1.0;
              if (s > 0.0 && on_board) {
                const long parity = static_cast<long>(std::floor(x)) + static_cast<long>(std::floor(y));
                sample = (on_squares && parity % 2 == 0) ? kIrBlack : kIrWhite;
              }
            }
            sum += sample;
          }
        }
        value = sum / (kIrSupersampling * kIrSupersampling);
      }
      image.at<uint8_t>(v, u) = cv::saturate_cast<uint8_t>(value + noise(rng));
    }
  }
  return image;
}

}  // namespace leaf_probe
