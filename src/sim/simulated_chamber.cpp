#include "leaf_probe/sim/simulated_chamber.h"

#include <string>

namespace leaf_probe {

namespace {
constexpr double kPathStartToleranceRad = 1e-6;
constexpr double kPoseToleranceM = 1e-6;
}  // namespace

Result<std::unique_ptr<SimulatedChamber>> SimulatedChamber::create(const Scene& scene, const SensingUnitFrames& frames,
                                                                   const KinectConfig& kinect,
                                                                   const ProfilometerConfig& profilometer,
                                                                   const JointVector& start,
                                                                   const JointLimits& limits) {
  if (!start.allFinite() || !limits.contains(start)) return Error{"start configuration is outside the joint limits"};
  auto caster = RayCaster::create(scene.mesh);
  if (!caster) return Error{"ray caster: " + caster.error()};
  return std::unique_ptr<SimulatedChamber>(
      new SimulatedChamber(frames, limits, start, std::move(*caster), kinect, profilometer));
}

SimulatedChamber::SimulatedChamber(const SensingUnitFrames& frames, const JointLimits& limits, const JointVector& start,
                                   std::unique_ptr<RayCaster> caster, const KinectConfig& kinect,
                                   const ProfilometerConfig& profilometer)
    : frames_(frames),
      limits_(limits),
      q_(start),
      caster_(std::move(caster)),
      kinect_(kinect, *caster_),
      profilometer_(profilometer, *caster_) {}

Status SimulatedChamber::executePath(const std::vector<JointVector>& path) {
  if (path.empty()) return Error{"empty path"};
  if ((path.front() - q_).cwiseAbs().maxCoeff() > kPathStartToleranceRad) {
    return Error{"path does not start at the current joint positions"};
  }
  for (const JointVector& q : path) {
    if (!q.allFinite() || !limits_.contains(q)) return Error{"path leaves the joint limits"};
  }
  q_ = path.back();
  ++stats_.paths_executed;
  return Status::Ok();
}

Result<DepthCapture> SimulatedChamber::captureDepth() {
  DepthCapture capture;
  capture.q = q_;
  DepthFrame frame = kinect_.render(kinematics_.forward(q_) * frames_.T_flange_kinect);
  const PinholeIntrinsics k = kinect_.intrinsics();
  capture.image.intrinsics = k;
  if (frame.depth_mm.type() != CV_16UC1 || frame.depth_mm.rows != k.height_px || frame.depth_mm.cols != k.width_px) {
    return Error{"simulated Kinect returned an image of the wrong size or type"};
  }
  capture.image.depth_mm.assign(frame.depth_mm.begin<uint16_t>(), frame.depth_mm.end<uint16_t>());
  ++stats_.depth_frames;
  return capture;
}

Result<std::vector<ScanProfile>> SimulatedChamber::sweep(const SweepMotion& motion) {
  const Isometry T_now = kinematics_.forward(q_);
  if ((T_now.matrix() - motion.T_base_flange_start.matrix()).cwiseAbs().maxCoeff() > kPoseToleranceM) {
    return Error{"sweep must start at the current flange pose"};
  }
  if (!(motion.length_m > 0.0) || !(motion.speed_mps > 0.0)) return Error{"sweep length and speed must be positive"};
  const Eigen::Vector3d direction = motion.direction_base.normalized();
  std::vector<ScanProfile> profiles;
  const double period_s = profilometer_.linePeriodS();
  for (int64_t n = 0;; ++n) {
    const double t = n * period_s;
    const double s = sweepDisplacement(motion, t);
    Isometry T_base_flange = motion.T_base_flange_start;
    T_base_flange.pretranslate(s * direction);
    ProfileLine line = profilometer_.scan(T_base_flange * frames_.T_flange_profilometer);
    ScanProfile profile;
    profile.line_index = n;
    profile.stamp_s = profilometer_.reportedStamp(t);
    profile.points = std::move(line.points);
    profiles.push_back(std::move(profile));
    if (s >= motion.length_m) break;
  }
  stats_.profile_lines += profiles.size();
  // The arm ends at the far end of the line, on the IK branch it started on.
  Isometry T_end = motion.T_base_flange_start;
  T_end.pretranslate(motion.length_m * direction);
  auto solutions = kinematics_.inverse(T_end, limits_);
  if (!solutions) return Error{"sweep end is unreachable: " + solutions.error()};
  q_ = *nearestSolution(*solutions, q_);
  return profiles;
}

Status SimulatedChamber::measure(const ProbeSpec& spec) {
  stats_.measure_time_s += spec.dwell_s;
  return Status::Ok();
}

}  // namespace leaf_probe
