#include "leaf_probe/sim/calibration_routines.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "leaf_probe/calibration/guided_routine.h"
#include "leaf_probe/common/json.h"
#include "leaf_probe/sim/chamber_rig.h"
#include "leaf_probe/sim/simulated_chamber.h"

namespace leaf_probe {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr int kMaxTriesPerPose = 50;

/// `axis` tilted by `tilt` towards azimuth `azimuth` (about an axis perpendicular to it).
Eigen::Vector3d tilted(const Eigen::Vector3d& axis, double tilt_rad, double azimuth_rad) {
  const Eigen::Matrix3d F = calibrationFrameWithZ(axis, azimuth_rad);
  return (std::cos(tilt_rad) * F.col(2) + std::sin(tilt_rad) * F.col(0)).normalized();
}

void addRectangle(TriangleMesh& mesh, const Isometry& T, double x0, double y0, double x1, double y1, LabelId label) {
  std::vector<Eigen::Vector3f> grid;
  for (double y : {y0, y1}) {
    for (double x : {x0, x1}) grid.push_back((T * Eigen::Vector3d(x, y, 0.0)).cast<float>());
  }
  mesh.addGrid(grid, 2, 2, label);
}

Scene sceneWith(const std::string& name, const std::function<void(TriangleMesh&)>& build) {
  Scene scene;
  scene.config.name = name;
  SurfaceLabel label;
  label.kind = SurfaceKind::kWall;
  label.name = name;
  scene.labels.push_back(label);
  build(scene.mesh);
  return scene;
}

Result<std::unique_ptr<SimulatedChamber>> chamberFor(const CalibrationRoutineSetup& setup, const Scene& scene) {
  return SimulatedChamber::create(scene, setup.cad, setup.world, setup.kinect, setup.profilometer, setup.start,
                                  setup.limits);
}

/// Moves the simulated arm to the IK solution of T_base_flange nearest to where it is (with `check`: the nearest
/// collision-free one, reached by a checked move).
Status moveTo(SimulatedChamber& chamber, const UrKinematics& kinematics, const JointLimits& limits,
              const Isometry& T_base_flange, const CalibrationMotionCheck* check = nullptr,
              const JointVector& home = JointVector::Zero()) {
  auto solutions = kinematics.inverse(T_base_flange, limits);
  if (!solutions || solutions->empty()) return Error{"unreachable"};
  const JointVector now = chamber.joints();
  if (!check) return chamber.executePath({now, *nearestSolution(*solutions, now)});
  std::vector<JointVector> free;
  for (const JointVector& q : *solutions) {
    if (check->valid(q)) free.push_back(q);
  }
  if (free.empty()) return Error{"in collision"};
  auto path = check->path(now, *nearestSolution(free, now), home);
  if (!path) return Error{path.error()};
  return chamber.executePath(*path);
}

std::optional<CalibrationMotionCheck> checkFor(const CalibrationRoutineSetup& setup, const CalibrationFixture& object) {
  if (!setup.arm) return std::nullopt;
  constexpr double kSpacingM = 0.01, kClearanceM = 0.02;
  return CalibrationMotionCheck(*setup.arm, fixtureSurfacePoints(object, kSpacingM), kClearanceM);
}

void say(const CalibrationRoutineSetup& setup, const std::string& text) {
  if (setup.progress) setup.progress(text);
}

/// A sweep across plate k there and back at the job's speed, the scanner looking at the plate (aimed with the CAD
/// mount), its line across the sweep; the lines as the profilometer stamped them and the flange poses of the joint
/// states the controller reported meanwhile.
Result<std::vector<CalibrationSweep>> recordSweepPair(SimulatedChamber& chamber, const CalibrationRoutineSetup& setup,
                                                      const CalibrationRoutineConfig& c, const UrKinematics& kinematics,
                                                      const Isometry& T_plate, const CalibrationMotionCheck* check,
                                                      int k) {
  const double cross = c.sweep_cross_deg * kDegToRad;
  for (int attempt = 0; attempt < kMaxTriesPerPose; ++attempt) {
    const double heading = (40.0 * k + 29.0 * attempt) * kDegToRad;
    const PlateCrossingSweep sweep = plateCrossingSweep(T_plate, heading, cross, c.scan_range_m, c.sweep_length_m);
    const Eigen::Vector3d d = sweep.direction_base;
    const Isometry T_start = sweep.T_base_scanner_start * setup.cad.T_flange_profilometer.inverse();
    Isometry T_end = T_start;
    T_end.pretranslate(c.sweep_length_m * d);
    // Both ends reachable on one IK branch, the start reached by a checked move.
    if (!kinematics.inverse(T_end, setup.limits)) continue;
    if (!moveTo(chamber, kinematics, setup.limits, T_start, check, setup.start)) continue;
    std::vector<CalibrationSweep> out;
    bool ok = true;
    for (int direction : {+1, -1}) {
      SweepMotion motion;
      motion.T_base_flange_start = direction > 0 ? T_start : T_end;
      motion.direction_base = direction * d;
      motion.length_m = c.sweep_length_m;
      motion.speed_mps = c.sweep_speed_mps;
      motion.accel_mps2 = motion.decel_mps2 = c.sweep_accel_mps2;
      auto profiles = chamber.sweep(motion);
      if (!profiles) {
        ok = false;
        break;
      }
      CalibrationSweep sweep;
      sweep.plate = k;
      for (const StampedJoints& state : chamber.sweepJointStates()) {
        sweep.poses.push_back({state.stamp_s, kinematics.forward(state.q)});
      }
      for (size_t j = 0; j < profiles->size(); j += static_cast<size_t>(c.sweep_line_stride)) {
        TimedProfileLine line;
        line.stamp_s = (*profiles)[j].stamp_s;
        const auto& points = (*profiles)[j].points;
        for (size_t i = 0; i < points.size(); i += static_cast<size_t>(c.sweep_point_stride)) {
          if (points[i].allFinite()) line.points.push_back(points[i].cast<double>());
        }
        if (!line.points.empty()) sweep.lines.push_back(std::move(line));
      }
      out.push_back(std::move(sweep));
    }
    if (ok) return out;
  }
  return Error{"profilometer routine: no reachable sweep across plate pose " + std::to_string(k)};
}

}  // namespace

CalibrationRoutineConfig::CalibrationRoutineConfig() {
  // A board on a stand in front of the robot, facing it and up.
  const Eigen::Vector3d normal = Eigen::Vector3d(-0.6, 0.0, 1.0).normalized();
  T_base_target.linear() = calibrationFrameWithZ(normal, 0.0);
  T_base_target.translation() = Eigen::Vector3d(0.95, -0.16, -0.40);
}

std::optional<ChessboardTarget> addFixtureToScene(Scene& scene, const CalibrationFixture& fixture) {
  auto add_label = [&](const std::string& name) {
    SurfaceLabel label;
    label.kind = SurfaceKind::kWall;
    label.name = name;
    scene.labels.push_back(label);
    return static_cast<LabelId>(scene.labels.size() - 1);
  };
  std::optional<ChessboardTarget> target;
  if (fixture.chessboard) {
    const FixtureChessboard& b = *fixture.chessboard;
    const double sq = b.spec.square_m;
    ChessboardTarget t;
    t.T_base_target = b.T_base_target;
    t.inner_cols = b.spec.inner_cols;
    t.inner_rows = b.spec.inner_rows;
    t.square_m = sq;
    t.label = add_label("calibration_chessboard");
    addRectangle(scene.mesh, b.T_base_target, -2.0 * sq, -2.0 * sq, (b.spec.inner_cols + 1) * sq,
                 (b.spec.inner_rows + 1) * sq, t.label);
    target = t;
  }
  if (!fixture.plates.empty()) {
    const LabelId label = add_label("calibration_plate");
    const double h = 0.5 * fixture.plate_size_m;
    for (const FixturePlate& p : fixture.plates) addRectangle(scene.mesh, fixturePlatePose(p), -h, -h, h, h, label);
  }
  if (fixture.tcp_point_m) {
    const Eigen::Vector3d& c = *fixture.tcp_point_m;
    scene.mesh.addBox(c + Eigen::Vector3d(-0.01, -0.01, -0.15), c + Eigen::Vector3d(0.01, 0.01, -0.02),
                      add_label("calibration_post"));
  }
  return target;
}

Result<std::vector<JointVector>> teachTcpJoints(const CalibrationRoutineSetup& setup, const Eigen::Vector3d& point,
                                                int count, unsigned seed) {
  if (!setup.arm) return Error{"teaching TCP poses needs the arm model (setup.arm)"};
  CalibrationRoutineConfig c;
  // The operator jogs from home in a natural arm configuration: the solution nearest to home that is free of
  // self-collision and reachable from home (the post itself is touched by design, so it is not an obstacle here).
  const CalibrationMotionCheck check(*setup.arm, {}, 0.0);
  const UrKinematics kinematics;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> tilt(c.tcp_min_tilt_deg, c.tcp_max_tilt_deg), spin(-60.0, 60.0);
  std::normal_distribution<double> touch(0.0, setup.world.tcp_touch_sigma_m), encoder(0.0, 1.0);
  std::vector<JointVector> taught;
  for (int i = 0; i < count; ++i) {
    bool done = false;
    for (int attempt = 0; attempt < kMaxTriesPerPose && !done; ++attempt) {
      const Eigen::Vector3d axis =
          tilted(-Eigen::Vector3d::UnitZ(), tilt(rng) * kDegToRad, (360.0 * i / count + 7.0 * attempt) * kDegToRad);
      Isometry T = Isometry::Identity();
      T.linear() = calibrationFrameWithZ(axis, spin(rng) * kDegToRad);
      const Eigen::Vector3d miss(touch(rng), touch(rng), touch(rng));
      T.translation() = point + miss - T.linear() * setup.world.tip_in_flange_m;  // the TRUE tip on the point
      auto solutions = kinematics.inverse(T, setup.limits);
      if (!solutions) continue;
      // Nearest to home first; the (costlier) move check only until one passes.
      std::vector<JointVector> free;
      for (const JointVector& q : *solutions) {
        if (check.valid(q)) free.push_back(q);
      }
      std::sort(free.begin(), free.end(), [&](const JointVector& a, const JointVector& b) {
        return (a - setup.start).cwiseAbs().maxCoeff() < (b - setup.start).cwiseAbs().maxCoeff();
      });
      constexpr size_t kMovesChecked = 2;
      for (size_t k = 0; k < free.size() && k < kMovesChecked && !done; ++k) {
        if (check.path(setup.start, free[k], setup.start)) {
          // What the pendant shows: the encoders' reading of the true joints.
          JointVector reported = free[k] + setup.world.encoder_offset_rad;
          for (int j = 0; j < kNumJoints; ++j) reported[j] += setup.world.encoder_noise_rad * encoder(rng);
          taught.push_back(reported);
          done = true;
        }
      }
    }
    if (!done) return Error{"teaching TCP pose " + std::to_string(i) + ": no reachable orientation"};
  }
  return taught;
}

Isometry platePose(const CalibrationRoutineConfig& c, int k) {
  Isometry T = Isometry::Identity();
  // Plate 0 level, the others tilted by 15..30 deg towards azimuths 40 deg apart (normals span 3D).
  const double tilt = k == 0 ? 0.0 : (15.0 + 15.0 * (k % 2)) * kDegToRad * c.plate_max_tilt_deg / 30.0;
  const Eigen::Vector3d n = tilted(Eigen::Vector3d::UnitZ(), tilt, k * 40.0 * kDegToRad);
  T.linear() = calibrationFrameWithZ(n, 0.3 * k);
  T.translation() = c.plate_centre_m + Eigen::Vector3d(0.04 * std::cos(k), 0.06 * std::sin(1.7 * k), 0.03 * (k % 3));
  return T;
}

Status runTcpRoutine(const CalibrationRoutineSetup& setup, const CalibrationRoutineConfig& c, const std::string& dir) {
  const Scene scene = sceneWith("tcp_calibration_post", [&](TriangleMesh& m) {
    m.addBox(c.tcp_point_m + Eigen::Vector3d(-0.01, -0.01, -0.15), c.tcp_point_m + Eigen::Vector3d(0.01, 0.01, -0.02),
             0);
  });
  auto chamber = chamberFor(setup, scene);
  if (!chamber) return Error{chamber.error()};
  const UrKinematics kinematics;
  std::mt19937 rng(c.seed);
  std::uniform_real_distribution<double> tilt(c.tcp_min_tilt_deg, c.tcp_max_tilt_deg), spin(-60.0, 60.0);
  std::vector<Isometry> poses;
  for (int i = 0; i < c.tcp_poses; ++i) {
    bool done = false;
    for (int attempt = 0; attempt < kMaxTriesPerPose && !done; ++attempt) {
      // The probe points down onto the calibration point, tilted towards an azimuth that goes round.
      const Eigen::Vector3d axis = tilted(-Eigen::Vector3d::UnitZ(), tilt(rng) * kDegToRad,
                                          (360.0 * i / c.tcp_poses + 7.0 * attempt) * kDegToRad);
      const Eigen::Matrix3d R = calibrationFrameWithZ(axis, spin(rng) * kDegToRad);
      // The tip touches the post by design: only the arm's self-collision and the chamber parts are checked.
      if ((*chamber)->jogTipTo(c.tcp_point_m, R) && (!setup.arm || !setup.arm->inSelfCollision((*chamber)->joints()))) {
        done = true;
      }
    }
    if (!done) return Error{"TCP routine: no reachable orientation for pose " + std::to_string(i)};
    poses.push_back(kinematics.forward(averagedJointsAtRest(**chamber, c.joint_average_s)));
  }
  say(setup, "tcp: " + std::to_string(poses.size()) + " poses with the tip on the calibration point");
  return writeTcpSession(dir, poses);
}

Status runHandEyeRoutine(const CalibrationRoutineSetup& setup, const CalibrationRoutineConfig& c,
                         const std::string& dir) {
  ChessboardTarget target;
  target.T_base_target = c.T_base_target;
  target.inner_cols = c.target.inner_cols;
  target.inner_rows = c.target.inner_rows;
  target.square_m = c.target.square_m;
  target.label = 0;
  const double sq = c.target.square_m;
  const Scene scene = sceneWith("chessboard", [&](TriangleMesh& m) {
    addRectangle(m, c.T_base_target, -2.0 * sq, -2.0 * sq, (c.target.inner_cols + 1) * sq,
                 (c.target.inner_rows + 1) * sq, 0);
  });
  auto chamber = chamberFor(setup, scene);
  if (!chamber) return Error{chamber.error()};
  (*chamber)->setTarget(target);
  CalibrationFixture board;
  board.chessboard = FixtureChessboard{c.target, c.T_base_target};
  const auto check = checkFor(setup, board);
  const UrKinematics kinematics;
  HandEyeSession session;
  session.target = c.target;
  session.intrinsics = (*chamber)->kinectIntrinsics();
  // Candidate views aimed with the CAD mount; the reachable (and, with the arm model, collision-free) ones are the
  // pool the best-conditioned set is chosen from; a view whose move fails is dropped and the set re-chosen.
  const std::vector<Isometry> views = handEyeCandidateViews(c.target, c.T_base_target, session.intrinsics,
                                                            c.handeye_views, c.handeye_candidates, c.seed);
  std::vector<Isometry> flanges;
  for (const Isometry& T_base_camera : views) {
    const Isometry T_base_flange = T_base_camera * setup.cad.T_flange_kinect.inverse();
    auto solutions = kinematics.inverse(T_base_flange, setup.limits);
    if (!solutions || solutions->empty()) continue;
    const bool free = !check || std::any_of(solutions->begin(), solutions->end(),
                                            [&](const JointVector& q) { return check->valid(q); });
    if (free) flanges.push_back(T_base_flange);
  }
  const size_t wanted = static_cast<size_t>(c.handeye_poses);
  if (flanges.size() < wanted) {
    return Error{"hand-eye routine: only " + std::to_string(flanges.size()) + " reachable views of " +
                 std::to_string(views.size()) + " candidates"};
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  std::vector<size_t> visited;
  std::vector<bool> excluded(flanges.size(), false);
  while (visited.size() < wanted) {
    const std::vector<size_t> chosen = selectHandEyeViews(flanges, c.handeye_poses, visited, excluded);
    if (chosen.size() <= visited.size()) {
      return Error{"hand-eye routine: no reachable view for pose " + std::to_string(visited.size())};
    }
    // The chosen view nearest (flange position) to where the arm is.
    const Eigen::Vector3d here = kinematics.forward((*chamber)->joints()).translation();
    size_t next = chosen[visited.size()];
    for (size_t k = visited.size(); k < chosen.size(); ++k) {
      if ((flanges[chosen[k]].translation() - here).norm() < (flanges[next].translation() - here).norm()) {
        next = chosen[k];
      }
    }
    if (!moveTo(**chamber, kinematics, setup.limits, flanges[next], check ? &*check : nullptr, setup.start)) {
      excluded[next] = true;
      continue;
    }
    visited.push_back(next);
    auto image = (*chamber)->captureIntensity();
    if (!image) return Error{image.error()};
    char name[32];
    std::snprintf(name, sizeof(name), "ir_%03zu.png", visited.size() - 1);
    if (!cv::imwrite(dir + "/" + name, *image)) return Error{dir + "/" + name + ": cannot write"};
    session.images.push_back(name);
    session.T_base_flange.push_back(kinematics.forward(averagedJointsAtRest(**chamber, c.joint_average_s)));
  }
  std::vector<Isometry> planned;
  for (size_t i : visited) planned.push_back(flanges[i]);
  say(setup, "hand-eye: " + std::to_string(session.images.size()) + " IR images of the chessboard, chosen from " +
                 std::to_string(flanges.size()) + " reachable of " + std::to_string(views.size()) +
                 " candidate views (conditioning " + std::to_string(handEyeConditioning(planned)) + ")");
  return writeHandEyeSession(dir, session);
}

Status runProfilometerRoutine(const CalibrationRoutineSetup& setup, const CalibrationRoutineConfig& c,
                              const std::string& dir) {
  const UrKinematics kinematics;
  ProfilometerSession session;
  session.initial_T_flange_scanner = setup.cad.T_flange_profilometer;
  std::mt19937 rng(c.seed);
  std::uniform_real_distribution<double> tilt(0.4 * c.line_max_tilt_deg, c.line_max_tilt_deg), offset(-0.05, 0.05);
  JointVector q = setup.start;
  for (int k = 0; k < c.plates; ++k) {
    // The operator puts the plate in its k-th pose; the arm scans it.
    const Isometry T_plate = platePose(c, k);
    const double h = 0.5 * c.plate_size_m;
    const Scene scene = sceneWith("plate", [&](TriangleMesh& m) { addRectangle(m, T_plate, -h, -h, h, h, 0); });
    CalibrationRoutineSetup here = setup;
    here.start = q;
    here.world.seed = setup.world.seed + 100 * k;
    auto chamber = chamberFor(here, scene);
    if (!chamber) return Error{chamber.error()};
    const Eigen::Vector3d n = T_plate.linear().col(2);
    CalibrationFixture object;
    object.plates.push_back({T_plate.translation(), n});
    object.plate_size_m = c.plate_size_m;
    const auto check = checkFor(setup, object);
    PlateObservation plate;
    const std::vector<double> tilts = plateLineTiltsDeg(c.lines_per_plate, c.line_max_tilt_deg, rng);
    for (int j = 0; j < c.lines_per_plate; ++j) {
      bool done = false;
      for (int attempt = 0; attempt < kMaxTriesPerPose && !done; ++attempt) {
        // Lines in different directions (spin over half a turn) and places on the plate, the sensor tilted (the
        // planned tilt first, a replacement draws another).
        const double tilt_deg = attempt == 0 ? tilts[j] : tilt(rng);
        const Eigen::Vector3d z = -tilted(n, tilt_deg * kDegToRad, (60.0 * j + 13.0 * attempt) * kDegToRad);
        Isometry T_base_scanner = Isometry::Identity();
        T_base_scanner.linear() = calibrationFrameWithZ(z, (180.0 * j / c.lines_per_plate + 5.0 * attempt) * kDegToRad);
        const Eigen::Vector3d spot = T_plate * Eigen::Vector3d(offset(rng), offset(rng), 0.0);
        T_base_scanner.translation() = spot - c.scan_range_m * z;
        if (!moveTo(**chamber, kinematics, setup.limits, T_base_scanner * setup.cad.T_flange_profilometer.inverse(),
                    check ? &*check : nullptr, setup.start)) {
          continue;
        }
        auto profile = (*chamber)->profileAtRest();
        if (!profile) return Error{profile.error()};
        ProfileSample line;
        line.T_base_flange = kinematics.forward(averagedJointsAtRest(**chamber, c.joint_average_s));
        for (const Eigen::Vector3f& p : profile->points) {
          if (p.allFinite()) line.points.push_back(p.cast<double>());
        }
        if (line.points.size() < 100) continue;  // the line missed the plate: the operator tries again
        plate.lines.push_back(std::move(line));
        done = true;
      }
      if (!done) {
        return Error{"profilometer routine: no line on plate pose " + std::to_string(k) + " for line " +
                     std::to_string(j)};
      }
    }
    if (k < c.time_offset_plates) {
      auto sweeps = recordSweepPair(**chamber, setup, c, kinematics, T_plate, check ? &*check : nullptr, k);
      if (!sweeps) return Error{sweeps.error()};
      for (CalibrationSweep& sweep : *sweeps) session.sweeps.push_back(std::move(sweep));
    }
    q = (*chamber)->trueJoints() + setup.world.encoder_offset_rad;
    session.plates.push_back(std::move(plate));
  }
  say(setup, "profilometer: " + std::to_string(c.plates) + " plate poses x " + std::to_string(c.lines_per_plate) +
                 " lines, " + std::to_string(session.sweeps.size()) + " sweeps for the time offset");
  return writeProfilometerSession(dir, session);
}

namespace {
void appendf(std::string& out, const char* format, ...) __attribute__((format(printf, 2, 3)));
void appendf(std::string& out, const char* format, ...) {
  char buf[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buf, sizeof(buf), format, args);
  va_end(args);
  out += buf;
}

/// The solvers' warnings and views left out, and the solutions far from the CAD values, as lines of the table.
void appendSolutionWarnings(const CalibrationRoutineSetup& setup, SimCalibrationReport& report) {
  for (const std::string& w : report.handeye.result.warnings)
    appendf(report.table, "hand-eye warning: %s\n", w.c_str());
  for (const std::string& v : report.handeye.rejected) appendf(report.table, "hand-eye view left out: %s\n", v.c_str());
  for (const std::string& w : report.profilometer.result.warnings) {
    appendf(report.table, "profilometer warning: %s\n", w.c_str());
  }
  Isometry tip_cad = Isometry::Identity(), tip_new = Isometry::Identity();
  tip_cad.translation() = setup.cad.tip_in_flange_m;
  tip_new.translation() = report.tcp.result.tip_in_flange_m;
  for (const std::string& w :
       {farFromCadWarning("the probe tip", tip_new, tip_cad),
        farFromCadWarning("the Kinect mount", report.handeye.result.T_flange_camera, setup.cad.T_flange_kinect)}) {
    if (!w.empty()) appendf(report.table, "warning: %s\n", w.c_str());
  }
}

/// The calibration files (tcp, kinect_handeye, profilometer .yaml) and the profilometer's convergence table and plot;
/// returns the table.
Result<std::string> writeSolutionFiles(const SimCalibrationReport& report, const std::string& out_dir) {
  if (auto s = writeTcpCalibration(report.tcp.file, out_dir + "/" + kTcpCalibrationFile); !s) return Error{s.error()};
  if (auto s = writeMountCalibration(report.handeye.file, "kinect_handeye", out_dir + "/" + kKinectCalibrationFile);
      !s) {
    return Error{s.error()};
  }
  if (auto s =
          writeMountCalibration(report.profilometer.file, "profilometer", out_dir + "/" + kProfilometerCalibrationFile);
      !s) {
    return Error{s.error()};
  }
  const std::string convergence = formatConvergenceTable(report.profilometer.result);
  std::ofstream(out_dir + "/profilometer_convergence.txt") << convergence;
  if (auto s = writeConvergencePlot(report.profilometer.result, out_dir + "/profilometer_convergence.png"); !s)
    return Error{s.error()};
  return convergence;
}

/// How far each solution lies from the world's truth (the report's error fields).
void scoreAgainstWorld(const CalibrationRoutineSetup& setup, SimCalibrationReport& report) {
  const WorldConfig& w = setup.world;
  report.tcp_error_mm = (report.tcp.result.tip_in_flange_m - w.tip_in_flange_m).norm() * 1e3;
  report.tcp_cad_error_mm = (setup.cad.tip_in_flange_m - w.tip_in_flange_m).norm() * 1e3;
  const Isometry& X_k = report.handeye.result.T_flange_camera;
  const Isometry& X_p = report.profilometer.result.T_flange_scanner;
  report.handeye_error_mm = translationError(X_k, w.T_flange_kinect) * 1e3;
  report.handeye_error_deg = rotationErrorDeg(X_k, w.T_flange_kinect);
  report.profilometer_error_mm = translationError(X_p, w.T_flange_profilometer) * 1e3;
  report.profilometer_error_deg = rotationErrorDeg(X_p, w.T_flange_profilometer);
  // The start delay: the world's against the calibrated one (uncalibrated: 0).
  const auto& time_offset = report.profilometer.time_offset;
  report.time_offset_error_s = (time_offset ? time_offset->time_offset_s : 0.0) - w.profilometer_start_delay_s;
}

/// The printed comparison: the convergence table, then each calibration's error against the world and the CAD
/// values' (and the start delay's, when calibrated) with the solver's own figures.
void appendComparisonTable(const CalibrationRoutineSetup& setup, const std::string& convergence,
                           SimCalibrationReport& report) {
  const WorldConfig& w = setup.world;
  const SensingUnitFrames* cad = &setup.cad;
  const TcpSolution& tcp = report.tcp;
  const HandEyeSolution& handeye = report.handeye;
  const ProfilometerSolution& prof = report.profilometer;
  const double rms_mm = prof.result.iterations.back().rms_m * 1e3;
  report.table += "\nprofilometer convergence (RMS point-to-plane, mm):\n" + convergence;
  appendf(report.table, "\n%-14s %12s %12s %12s %12s  %s\n", "calibration", "error mm", "error deg", "CAD mm",
          "CAD deg", "figures");
  appendf(report.table, "%-14s %12.3f %12s %12.3f %12s  SE %.3f/%.3f/%.3f mm (paper 0.16/0.16/0.17)\n", "tcp",
          report.tcp_error_mm, "-", report.tcp_cad_error_mm, "-", tcp.file.standard_error_mm.x(),
          tcp.file.standard_error_mm.y(), tcp.file.standard_error_mm.z());
  appendf(report.table,
          "%-14s %12.3f %12.3f %12.3f %12.3f  %d poses, residual %.3f mm / %.3f deg, reprojection %.3f px\n", "kinect",
          report.handeye_error_mm, report.handeye_error_deg,
          translationError(cad->T_flange_kinect, w.T_flange_kinect) * 1e3,
          rotationErrorDeg(cad->T_flange_kinect, w.T_flange_kinect), handeye.result.samples, handeye.result.residual_mm,
          handeye.result.residual_deg, handeye.reprojection_rms_px);
  appendf(report.table, "%-14s %12.3f %12.3f %12.3f %12.3f  %d iterations, RMS %.3f mm (paper 0.39)\n", "profilometer",
          report.profilometer_error_mm, report.profilometer_error_deg,
          translationError(cad->T_flange_profilometer, w.T_flange_profilometer) * 1e3,
          rotationErrorDeg(cad->T_flange_profilometer, w.T_flange_profilometer), prof.result.solver_iterations, rms_mm);
  if (prof.time_offset) {
    const double offset_s = prof.time_offset->time_offset_s;
    appendf(report.table,
            "%-14s %9.4f ms %12s %9.4f ms %12s  %.4f ms (SE %.4f ms, world %.4f ms, jitter %.3f ms), %d sweeps, RMS "
            "%.4f -> %.4f mm\n",
            "start delay", report.time_offset_error_s * 1e3, "-", -w.profilometer_start_delay_s * 1e3, "-",
            offset_s * 1e3, prof.time_offset->standard_error_s * 1e3, w.profilometer_start_delay_s * 1e3,
            w.profilometer_jitter_s * 1e3, prof.time_offset->sweeps, prof.time_offset->rms_zero_m * 1e3,
            prof.time_offset->rms_m * 1e3);
  }
}

/// calibration_report.json's figures.
Json calibrationReportJson(const SimCalibrationReport& report) {
  const TcpSolution& tcp = report.tcp;
  const HandEyeSolution& handeye = report.handeye;
  const ProfilometerSolution& prof = report.profilometer;
  Json json;
  json["tcp"] = {{"error_mm", report.tcp_error_mm},
                 {"cad_error_mm", report.tcp_cad_error_mm},
                 {"standard_error_mm", jsonArray(tcp.file.standard_error_mm)}};
  json["handeye"] = {{"error_mm", report.handeye_error_mm},
                     {"error_deg", report.handeye_error_deg},
                     {"residual_mm", handeye.result.residual_mm},
                     {"residual_deg", handeye.result.residual_deg},
                     {"poses", handeye.result.samples}};
  json["profilometer"] = {{"error_mm", report.profilometer_error_mm},
                          {"error_deg", report.profilometer_error_deg},
                          {"iterations", prof.result.solver_iterations},
                          {"rms_mm", prof.result.iterations.back().rms_m * 1e3},
                          {"planes", prof.result.planes},
                          {"lines", prof.result.lines},
                          {"time_offset_s", prof.time_offset ? prof.time_offset->time_offset_s : 0.0},
                          {"time_offset_error_s", report.time_offset_error_s},
                          {"time_offset_standard_error_s", prof.time_offset ? prof.time_offset->standard_error_s : 0.0},
                          {"sweeps", prof.time_offset ? prof.time_offset->sweeps : 0}};
  return json;
}

}  // namespace

Result<SimCalibrationReport> runSimulatedCalibration(const CalibrationRoutineSetup& setup,
                                                     const CalibrationRoutineConfig& config,
                                                     const std::string& out_dir) {
  const std::string sessions = out_dir + "/sessions";
  if (auto s = runTcpRoutine(setup, config, sessions + "/tcp"); !s) return Error{s.error()};
  if (auto s = runHandEyeRoutine(setup, config, sessions + "/handeye"); !s) return Error{s.error()};
  if (auto s = runProfilometerRoutine(setup, config, sessions + "/profilometer"); !s) return Error{s.error()};
  return solveSimulatedSessions(setup, out_dir, "simulated calibration routine");
}

Result<SimCalibrationReport> solveSimulatedSessions(const CalibrationRoutineSetup& setup, const std::string& out_dir,
                                                    const std::string& source) {
  SimCalibrationReport report;
  const std::string sessions = out_dir + "/sessions";
  auto tcp = solveTcpSession(sessions + "/tcp");
  if (!tcp) return Error{tcp.error()};
  auto handeye = solveHandEyeSession(sessions + "/handeye");
  if (!handeye) return Error{handeye.error()};
  auto prof = solveProfilometerSession(sessions + "/profilometer");
  if (!prof) return Error{prof.error()};
  report.tcp = std::move(*tcp);
  report.handeye = std::move(*handeye);
  report.profilometer = std::move(*prof);
  appendSolutionWarnings(setup, report);
  report.tcp.file.source = source + ", session " + sessions + "/tcp";
  report.handeye.file.source = source + ", session " + sessions + "/handeye";
  report.profilometer.file.source = source + ", session " + sessions + "/profilometer";
  auto convergence = writeSolutionFiles(report, out_dir);
  if (!convergence) return convergence.failure();
  scoreAgainstWorld(setup, report);
  appendComparisonTable(setup, *convergence, report);
  if (!writeJsonFile(out_dir + "/calibration_report.json", calibrationReportJson(report))) {
    return Error{out_dir + "/calibration_report.json: write failed"};
  }
  return report;
}

}  // namespace leaf_probe
