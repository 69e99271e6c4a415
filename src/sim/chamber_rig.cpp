#include "leaf_probe/sim/chamber_rig.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace leaf_probe {

JointVector averagedJointsAtRest(SimulatedChamber& chamber, double window_s) {
  constexpr double kStreamRateHz = 125.0;
  const int readings = std::max(1, static_cast<int>(std::lround(window_s * kStreamRateHz)));
  JointVector sum = JointVector::Zero();
  for (int i = 0; i < readings; ++i) sum += chamber.joints();
  return sum / readings;
}

Status ChamberRig::move(const std::vector<JointVector>& path) {
  ++moves;
  return chamber_.executePath(path);
}

Result<std::vector<Eigen::Vector3d>> ChamberRig::profile() {
  auto line = chamber_.profileAtRest();
  if (!line) return Error{line.error()};
  std::vector<Eigen::Vector3d> points;
  for (const Eigen::Vector3f& p : line->points) {
    if (p.allFinite()) points.push_back(p.cast<double>());
  }
  return points;
}

Result<RecordedSweep> ChamberRig::sweep(const CalibrationSweepMotion& motion) {
  ++sweeps;
  SweepMotion m;
  m.T_base_flange_start = motion.T_base_flange_start;
  m.direction_base = motion.direction_base;
  m.length_m = motion.length_m;
  m.speed_mps = motion.speed_mps;
  m.accel_mps2 = m.decel_mps2 = motion.accel_mps2;
  auto profiles = chamber_.sweep(m);
  if (!profiles) return Error{profiles.error()};
  RecordedSweep out;
  for (const ScanProfile& p : *profiles) {
    TimedProfileLine line;
    line.stamp_s = p.stamp_s;
    for (const Eigen::Vector3f& q : p.points) {
      if (q.allFinite()) line.points.push_back(q.cast<double>());
    }
    out.lines.push_back(std::move(line));
  }
  for (const StampedJoints& state : chamber_.sweepJointStates()) out.joint_states.emplace_back(state.stamp_s, state.q);
  return out;
}

Result<SimCalibrationReport> runGuidedSimulatedCalibration(const CalibrationRoutineSetup& setup, const Scene& scene,
                                                           const CalibrationRoutineFile& routine,
                                                           const std::string& out_dir) {
  if (!setup.arm) return Error{"the guided routines in process need the arm model (setup.arm)"};
  const CalibrationFixture& fixture = routine.fixture;
  if (!fixture.tcp_point_m) return Error{"the fixture has no TCP point (fixture.tcp_point_m)"};
  Scene world_scene = scene;
  const auto target = addFixtureToScene(world_scene, fixture);
  auto chamber = SimulatedChamber::create(world_scene, setup.cad, setup.world, setup.kinect, setup.profilometer,
                                          setup.start, setup.limits);
  if (!chamber) return Error{chamber.error()};
  (*chamber)->setTarget(target);
  ChamberRig rig(**chamber);
  const GuidedRoutineConfig& config = routine.routine;
  const CalibrationMotionCheck check(*setup.arm, fixtureSurfacePoints(fixture, config.obstacle_spacing_m),
                                     config.clearance_m);
  const GuidedRoutineContext context{&rig, &check, setup.cad, setup.start, setup.progress};
  const std::string sessions = out_dir + "/sessions";
  std::error_code ec;
  for (const char* name : {"tcp", "handeye", "profilometer"}) std::filesystem::remove_all(sessions + "/" + name, ec);
  // The operator's teaching (as calibrate_sim --teach-tcp: routine seed 3 gives its default seed 5), then the replay.
  constexpr int kTaughtPoses = 8;
  auto taught = teachTcpJoints(setup, *fixture.tcp_point_m, kTaughtPoses, config.seed + 2);
  if (!taught) return Error{taught.error()};
  if (auto s = runGuidedTcp(context, *taught, config, sessions + "/tcp"); !s) return Error{s.error()};
  if (auto s = runGuidedHandEye(context, fixture, config, sessions + "/handeye"); !s) return Error{s.error()};
  if (auto s = runGuidedProfilometer(context, fixture, config, sessions + "/profilometer"); !s) return Error{s.error()};
  return solveSimulatedSessions(setup, out_dir, "guided routine in process (ChamberRig, calibrate_sim --guided)");
}

}  // namespace leaf_probe
