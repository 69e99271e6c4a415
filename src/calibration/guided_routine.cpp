#include "leaf_probe/calibration/guided_routine.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "leaf_probe/calibration/handeye_views.h"
#include "leaf_probe/common/format.h"
#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kPostHalfWidthM = 0.01;  // the TCP calibration post's cross-section (as the simulated one)
constexpr double kPostTopBelowPointM = 0.02;
constexpr double kPostLengthM = 0.13;
constexpr double kTcpClearFactor = 4.0;  // moves between taught poses go this many approach distances above them

/// `axis` tilted by `tilt` towards azimuth `azimuth` (about an axis perpendicular to it).
Eigen::Vector3d tilted(const Eigen::Vector3d& axis, double tilt_rad, double azimuth_rad) {
  const Eigen::Matrix3d F = calibrationFrameWithZ(axis, azimuth_rad);
  return (std::cos(tilt_rad) * F.col(2) + std::sin(tilt_rad) * F.col(0)).normalized();
}

Result<Eigen::Vector3d> vector3(YamlReader& r, const std::string& key, bool unit) {
  std::vector<double> v;
  r.read(key, v, 3);
  if (v.size() != 3) return Error{r.file() + ": " + r.path(key) + ": expected 3 numbers"};
  Eigen::Vector3d out(v[0], v[1], v[2]);
  if (!out.allFinite()) return Error{r.file() + ": " + r.path(key) + ": expected finite numbers"};
  if (unit) {
    if (out.norm() < 1e-9) return Error{r.file() + ": " + r.path(key) + ": must not be zero"};
    out.normalize();
  }
  return out;
}

Result<std::vector<Eigen::Vector3d>> vectorList(YamlReader& r, const std::string& key, bool unit) {
  const YAML::Node list = r.raw(key);
  std::vector<Eigen::Vector3d> out;
  if (!list) return out;
  if (!list.IsSequence()) return Error{r.file() + ": " + r.path(key) + ": expected a list of [x, y, z]"};
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string where = r.file() + ": " + r.path(key) + "[" + std::to_string(i) + "]";
    if (!list[i].IsSequence() || list[i].size() != 3) return Error{where + ": expected [x, y, z]"};
    Eigen::Vector3d v;
    try {
      for (int k = 0; k < 3; ++k) v[k] = list[i][k].as<double>();
    } catch (const YAML::Exception&) {
      return Error{where + ": expected numbers"};
    }
    if (!v.allFinite()) return Error{where + ": expected finite numbers"};
    if (unit) {
      if (v.norm() < 1e-9) return Error{where + ": must not be zero"};
      v.normalize();
    }
    out.push_back(v);
  }
  return out;
}

void sampleRectangle(const Isometry& T, double x0, double y0, double x1, double y1, double spacing,
                     std::vector<Eigen::Vector3d>& out) {
  const int nx = std::max(2, static_cast<int>(std::ceil((x1 - x0) / spacing)) + 1);
  const int ny = std::max(2, static_cast<int>(std::ceil((y1 - y0) / spacing)) + 1);
  for (int i = 0; i < nx; ++i) {
    for (int j = 0; j < ny; ++j) {
      out.push_back(T * Eigen::Vector3d(x0 + (x1 - x0) * i / (nx - 1), y0 + (y1 - y0) * j / (ny - 1), 0.0));
    }
  }
}

void say(const GuidedRoutineContext& c, const std::string& text) {
  if (c.progress) c.progress(text);
}

/// Moves the arm to `goal` along a checked path.
Status moveChecked(const GuidedRoutineContext& c, const JointVector& goal) {
  auto now = c.rig->joints();
  if (!now) return Error{now.error()};
  auto path = c.check->path(*now, goal, c.home);
  if (!path) return Error{path.error()};
  return c.rig->move(*path);
}

/// The collision-free IK solution of T_base_flange nearest to `reference`, or nullopt.
std::optional<JointVector> validSolution(const GuidedRoutineContext& c, const UrKinematics& kinematics,
                                         const Isometry& T_base_flange, const JointVector& reference) {
  auto solutions = kinematics.inverse(T_base_flange, c.check->arm().limits());
  if (!solutions) return std::nullopt;
  std::vector<JointVector> free;
  for (const JointVector& q : *solutions) {
    if (c.check->valid(q)) free.push_back(q);
  }
  if (free.empty()) return std::nullopt;
  return nearestSolution(free, reference);
}

/// Time from the start at which a trapezoidal profile (symmetric acceleration) has covered s of length.
double timeAtDisplacement(double s, double length, double speed, double accel) {
  const double ramp = speed * speed / (2.0 * accel);
  if (2.0 * ramp > length) {
    const double half = length / 2.0, peak_t = std::sqrt(2.0 * half / accel);
    return s <= half ? std::sqrt(2.0 * s / accel) : 2.0 * peak_t - std::sqrt(2.0 * std::max(0.0, length - s) / accel);
  }
  const double cruise_end = length - ramp;
  if (s <= ramp) return std::sqrt(2.0 * s / accel);
  if (s <= cruise_end) return speed / accel + (s - ramp) / speed;
  return speed / accel + (cruise_end - ramp) / speed + speed / accel -
         std::sqrt(2.0 * std::max(0.0, length - s) / accel);
}

constexpr double kSweepStepM = 0.005;          // joint waypoints along a calibration sweep
constexpr double kMaxSweepJointStepRad = 0.2;  // a larger step between them is a branch switch

/// The sweep's lines kept: every stride-th, its points on the plate (CAD mount, the pose at the stamp).
CalibrationSweep keptSweep(const RecordedSweep& recorded, const GuidedRoutineContext& c,
                           const GuidedRoutineConfig& config, const Isometry& T_plate, double radius, int plate) {
  const UrKinematics kinematics;
  CalibrationSweep sweep;
  sweep.plate = plate;
  for (const auto& [stamp, q] : recorded.joint_states) sweep.poses.push_back({stamp, kinematics.forward(q)});
  std::stable_sort(sweep.poses.begin(), sweep.poses.end(),
                   [](const StampedFlangePose& a, const StampedFlangePose& b) { return a.stamp_s < b.stamp_s; });
  for (size_t j = 0; j < recorded.lines.size(); j += static_cast<size_t>(config.sweep_line_stride)) {
    const TimedProfileLine& line = recorded.lines[j];
    Isometry T_flange;
    if (!interpolateFlangePose(sweep.poses, line.stamp_s, &T_flange)) continue;
    const Isometry T_plate_scanner = T_plate.inverse() * T_flange * c.cad.T_flange_profilometer;
    TimedProfileLine kept;
    kept.stamp_s = line.stamp_s;
    for (size_t i = 0; i < line.points.size(); i += static_cast<size_t>(config.sweep_point_stride)) {
      const Eigen::Vector3d local = T_plate_scanner * line.points[i];
      if (std::abs(local.z()) <= config.plane_tolerance_m && local.head<2>().norm() <= radius) {
        kept.points.push_back(line.points[i]);
      }
    }
    if (!kept.points.empty()) sweep.lines.push_back(std::move(kept));
  }
  return sweep;
}

}  // namespace

std::vector<double> plateLineTiltsDeg(int lines, double max_tilt_deg, std::mt19937& rng) {
  std::vector<double> tilts;
  const double lo = 0.4 * max_tilt_deg;
  for (int j = 0; j < lines; ++j) tilts.push_back(lo + (max_tilt_deg - lo) * (j + 0.5) / std::max(lines, 1));
  std::shuffle(tilts.begin(), tilts.end(), rng);
  return tilts;
}

PlateCrossingSweep plateCrossingSweep(const Isometry& T_plate, double heading_rad, double cross_rad, double range_m,
                                      double length_m) {
  const Eigen::Vector3d n = T_plate.linear().col(2);
  const Eigen::Vector3d t = T_plate.linear() * Eigen::Vector3d(std::cos(heading_rad), std::sin(heading_rad), 0.0);
  PlateCrossingSweep out;
  out.direction_base = std::cos(cross_rad) * t + std::sin(cross_rad) * n;
  Isometry& T = out.T_base_scanner_start;
  T.linear().col(2) = -n;
  T.linear().col(0) = n.cross(t).normalized();
  T.linear().col(1) = T.linear().col(2).cross(T.linear().col(0));
  T.translation() = T_plate.translation() + range_m * n - 0.5 * length_m * out.direction_base;
  return out;
}

namespace {

/// A sweep there and back across plate k: reachable on one IK branch, every waypoint collision-free.
Result<std::vector<CalibrationSweep>> guidedSweepPair(const GuidedRoutineContext& c, const GuidedRoutineConfig& config,
                                                      const Isometry& T_plate, double radius, int k, int* rejected) {
  const UrKinematics kinematics;
  const double cross = config.sweep_cross_deg * kDegToRad;
  const int steps = std::max(2, static_cast<int>(std::ceil(config.sweep_length_m / kSweepStepM)));
  for (int attempt = 0; attempt < config.max_tries_per_pose; ++attempt) {
    const double heading = (40.0 * k + 29.0 * attempt) * kDegToRad;
    const PlateCrossingSweep sweep =
        plateCrossingSweep(T_plate, heading, cross, config.scan_range_m, config.sweep_length_m);
    const Eigen::Vector3d d = sweep.direction_base;
    const Isometry T_start = sweep.T_base_scanner_start * c.cad.T_flange_profilometer.inverse();
    auto now = c.rig->joints();
    if (!now) return Error{now.error()};
    const auto q_start = validSolution(c, kinematics, T_start, *now);
    if (!q_start || !c.check->path(*now, *q_start, c.home)) {
      ++*rejected;
      continue;
    }
    CalibrationSweepMotion forward;
    forward.T_base_flange_start = T_start;
    forward.direction_base = d;
    forward.length_m = config.sweep_length_m;
    forward.speed_mps = config.sweep_speed_mps;
    forward.accel_mps2 = config.sweep_accel_mps2;
    forward.path = {*q_start};
    forward.times_s = {0.0};
    bool free = true;
    for (int i = 1; i <= steps && free; ++i) {
      const double s_m = config.sweep_length_m * i / steps;
      Isometry T = T_start;
      T.pretranslate(s_m * d);
      auto solutions = kinematics.inverse(T, c.check->arm().limits());
      if (!solutions || solutions->empty()) {
        free = false;
        break;
      }
      const JointVector q = *nearestSolution(*solutions, forward.path.back());
      free = (q - forward.path.back()).cwiseAbs().maxCoeff() <= kMaxSweepJointStepRad && c.check->valid(q);
      forward.path.push_back(q);
      forward.times_s.push_back(
          timeAtDisplacement(s_m, config.sweep_length_m, config.sweep_speed_mps, config.sweep_accel_mps2));
    }
    if (!free) {
      ++*rejected;
      continue;
    }
    if (auto s = moveChecked(c, *q_start); !s)
      return Error{"profilometer sweep, plate " + std::to_string(k) + ": " + s.error()};
    // Back along the same waypoints (the profile is symmetric: the same times).
    CalibrationSweepMotion backward = forward;
    backward.T_base_flange_start = kinematics.forward(forward.path.back());
    backward.direction_base = -d;
    std::reverse(backward.path.begin(), backward.path.end());
    // A stream that drops a few lines is fine; a gap while the line crosses the plate (the PC loaded, the stream
    // stalled) leaves too little to time: the pair is taken again, a few times, before a clear error.
    constexpr double kMaxLineGapS = 0.05;  // 5 mm of sweep at 0.1 m/s
    constexpr int kSweepRepeats = 3;
    double worst_gap = 0.0;
    for (int repeat = 0; repeat < kSweepRepeats; ++repeat) {
      if (repeat > 0) {
        if (auto s = moveChecked(c, *q_start); !s)
          return Error{"profilometer sweep, plate " + std::to_string(k) + ": " + s.error()};
      }
      std::vector<CalibrationSweep> out;
      double gap = 0.0;
      for (const CalibrationSweepMotion* motion : {&forward, &backward}) {
        auto recorded = c.rig->sweep(*motion);
        if (!recorded) return Error{"profilometer sweep, plate " + std::to_string(k) + ": " + recorded.error()};
        out.push_back(keptSweep(*recorded, c, config, T_plate, radius, k));
        const auto& lines = out.back().lines;
        for (size_t i = 1; i < lines.size(); ++i) gap = std::max(gap, lines[i].stamp_s - lines[i - 1].stamp_s);
        if (lines.size() < 2) gap = INFINITY;
      }
      if (gap <= kMaxLineGapS) return out;
      worst_gap = gap;
      say(c, "profilometer sweep, plate " + std::to_string(k) + ": a gap of " + formatFixed(gap) +
                 " s in the profiles while crossing the plate; taken again");
    }
    return Error{"profilometer sweep, plate " + std::to_string(k) + ": the profiles had a gap of " +
                 formatFixed(worst_gap) + " s (> " + formatFixed(kMaxLineGapS) + " s) while crossing the plate in " +
                 std::to_string(kSweepRepeats) +
                 " tries: too few lines to time the profilometer (is its stream stalling? the PC's load)"};
  }
  return Error{"profilometer routine: no reachable, collision-free sweep across plate " + std::to_string(k) + " (" +
               std::to_string(*rejected) + " candidates rejected)"};
}

}  // namespace

Eigen::Matrix3d calibrationFrameWithZ(const Eigen::Vector3d& z_axis, double spin_rad) {
  const Eigen::Vector3d z = z_axis.normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - z.x() * z;
  if (x.norm() < 0.1) x = Eigen::Vector3d::UnitY() - z.y() * z;
  x.normalize();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return R * Eigen::AngleAxisd(spin_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

Isometry fixturePlatePose(const FixturePlate& plate) {
  Isometry T = Isometry::Identity();
  T.linear() = calibrationFrameWithZ(plate.normal, 0.0);
  T.translation() = plate.centre_m;
  return T;
}

Result<CalibrationRoutineFile> loadCalibrationRoutineConfig(const YAML::Node& root, const std::string& file) {
  CalibrationRoutineFile out;
  YamlReader top(root, file, "");
  YamlReader fx = top.child("fixture");
  if (fx.has("chessboard")) {
    YamlReader b = fx.child("chessboard");
    FixtureChessboard board;
    b.read("inner_cols", board.spec.inner_cols, 3, 50);
    b.read("inner_rows", board.spec.inner_rows, 3, 50);
    b.read("square_m", board.spec.square_m, 0.005, 0.5);
    auto origin = vector3(b, "origin_m", false);
    auto normal = vector3(b, "normal", true);
    auto x_axis = vector3(b, "x_axis", true);
    if (!origin) return Error{origin.error()};
    if (!normal) return Error{normal.error()};
    if (!x_axis) return Error{x_axis.error()};
    Eigen::Vector3d x = *x_axis - x_axis->dot(*normal) * *normal;
    if (x.norm() < 0.1) return Error{file + ": fixture.chessboard.x_axis: (nearly) parallel to the normal"};
    x.normalize();
    board.T_base_target.linear().col(0) = x;
    board.T_base_target.linear().col(1) = normal->cross(x);
    board.T_base_target.linear().col(2) = *normal;
    board.T_base_target.translation() = *origin;
    out.fixture.chessboard = board;
  }
  if (fx.has("plates")) {
    YamlReader p = fx.child("plates");
    p.read("size_m", out.fixture.plate_size_m, 0.05, 2.0);
    auto centres = vectorList(p, "centres_m", false);
    auto normals = vectorList(p, "normals", true);
    if (!centres) return Error{centres.error()};
    if (!normals) return Error{normals.error()};
    if (centres->size() != normals->size()) {
      return Error{file + ": fixture.plates: " + std::to_string(centres->size()) + " centres_m but " +
                   std::to_string(normals->size()) + " normals"};
    }
    for (size_t i = 0; i < centres->size(); ++i) out.fixture.plates.push_back({(*centres)[i], (*normals)[i]});
  }
  if (fx.has("tcp_point_m")) {
    auto point = vector3(fx, "tcp_point_m", false);
    if (!point) return Error{point.error()};
    out.fixture.tcp_point_m = *point;
  }
  YamlReader r = top.child("routine");
  GuidedRoutineConfig& c = out.routine;
  r.read("handeye_poses", c.handeye_poses, 3, 200);
  r.read("handeye_min_distance_m", c.handeye_min_distance_m, 0.2, 3.0);
  r.read("handeye_max_distance_m", c.handeye_max_distance_m, 0.2, 3.0);
  r.read("handeye_min_tilt_deg", c.handeye_min_tilt_deg, 0.0, 60.0);
  r.read("handeye_max_tilt_deg", c.handeye_max_tilt_deg, 1.0, 60.0);
  r.read("handeye_candidates", c.handeye_candidates, 3, 5000);
  r.read("handeye_max_spin_deg", c.handeye_max_spin_deg, 0.0, 180.0);
  r.read("lines_per_plate", c.lines_per_plate, 2, 100);
  r.read("scan_range_m", c.scan_range_m, 0.05, 2.0);
  r.read("line_max_tilt_deg", c.line_max_tilt_deg, 1.0, 60.0);
  r.read("spot_offset_m", c.spot_offset_m, 0.0, 0.5);
  r.read("plane_tolerance_m", c.plane_tolerance_m, 0.001, 0.1);
  r.read("min_points_per_line", c.min_points_per_line, 20, 100000);
  r.read("time_offset_plates", c.time_offset_plates, 0, 1000);
  r.read("sweep_length_m", c.sweep_length_m, 0.02, 1.0);
  r.read("sweep_speed_mps", c.sweep_speed_mps, 0.005, 1.0);
  r.read("sweep_accel_mps2", c.sweep_accel_mps2, 0.01, 10.0);
  r.read("sweep_cross_deg", c.sweep_cross_deg, 5.0, 60.0);
  r.read("sweep_line_stride", c.sweep_line_stride, 1, 10000);
  r.read("sweep_point_stride", c.sweep_point_stride, 1, 10000);
  r.read("tcp_approach_m", c.tcp_approach_m, 0.01, 0.3);
  r.read("clearance_m", c.clearance_m, 0.0, 0.2);
  r.read("obstacle_spacing_m", c.obstacle_spacing_m, 0.002, 0.1);
  r.read("max_tries_per_pose", c.max_tries_per_pose, 1, 10000);
  r.read("settle_s", c.settle_s, 0.0, 10.0);
  r.read("joint_average_s", c.joint_average_s, 0.0, 5.0);
  r.read("seed", c.seed);
  if (c.handeye_min_distance_m > c.handeye_max_distance_m) {
    r.fail("handeye_min_distance_m", "must not exceed handeye_max_distance_m");
  }
  if (c.handeye_min_tilt_deg > c.handeye_max_tilt_deg) {
    r.fail("handeye_min_tilt_deg", "must not exceed handeye_max_tilt_deg");
  }
  if (c.handeye_candidates < c.handeye_poses) r.fail("handeye_candidates", "must be at least handeye_poses");
  if (auto s = top.finish(); !s) return Error{s.error()};
  return out;
}

Result<CalibrationRoutineFile> loadCalibrationRoutineFile(const std::string& path) {
  auto root = loadYamlFile(path);
  if (!root) return Error{root.error()};
  return loadCalibrationRoutineConfig(*root, path);
}

std::vector<Eigen::Vector3d> fixtureSurfacePoints(const CalibrationFixture& f, double spacing) {
  std::vector<Eigen::Vector3d> points;
  if (f.chessboard) {
    const ChessboardSpec& s = f.chessboard->spec;
    sampleRectangle(f.chessboard->T_base_target, -2.0 * s.square_m, -2.0 * s.square_m, (s.inner_cols + 1) * s.square_m,
                    (s.inner_rows + 1) * s.square_m, spacing, points);
  }
  const double h = 0.5 * f.plate_size_m;
  for (const FixturePlate& p : f.plates) sampleRectangle(fixturePlatePose(p), -h, -h, h, h, spacing, points);
  if (f.tcp_point_m) {
    // The post: its four sides from just below the point downwards.
    const Eigen::Vector3d top = *f.tcp_point_m - Eigen::Vector3d(0, 0, kPostTopBelowPointM);
    const int n = std::max(2, static_cast<int>(std::ceil(kPostLengthM / spacing)) + 1);
    for (int i = 0; i < n; ++i) {
      const double z = top.z() - kPostLengthM * i / (n - 1);
      for (double dx : {-kPostHalfWidthM, kPostHalfWidthM}) {
        for (double dy : {-kPostHalfWidthM, kPostHalfWidthM}) points.emplace_back(top.x() + dx, top.y() + dy, z);
      }
    }
  }
  return points;
}

CalibrationMotionCheck::CalibrationMotionCheck(const ArmModel& arm, std::vector<Eigen::Vector3d> obstacles,
                                               double clearance_m)
    : arm_(&arm),
      obstacles_(std::move(obstacles)),
      index_(obstacles_),
      none_(std::vector<Eigen::Vector3d>{}),
      validator_(arm),
      clearance_m_(clearance_m) {}

void CalibrationMotionCheck::setMapPoints(const std::vector<Eigen::Vector3d>& points) {
  map_ = points;
  std::vector<Eigen::Vector3d> all = obstacles_;
  all.insert(all.end(), map_.begin(), map_.end());
  index_ = ObstaclePoints(all);
}

bool CalibrationMotionCheck::valid(const JointVector& q) const { return why(q).empty(); }

std::string CalibrationMotionCheck::why(const JointVector& q) const {
  if (arm_->inSelfCollision(q)) {
    const std::string detail = arm_->describeSelfCollision(q);
    return detail.empty() ? "self-collision or collision with the chamber's fixed parts" : detail;
  }
  std::vector<Obb> boxes;
  arm_->boxesInBase(q, boxes);
  for (size_t b = 0; b < boxes.size(); ++b) {
    Obb grown = boxes[b];
    grown.half_extents_m.array() += clearance_m_;
    if (index_.anyInside(grown)) {
      return "the box on DH frame " + std::to_string(arm_->boxes()[b].frame) + " is within " +
             formatFixed(clearance_m_) + " m of the fixture or the map";
    }
  }
  return "";
}

bool CalibrationMotionCheck::straightFree(const JointVector& from, const JointVector& to) const {
  return validator_.validate({from, to}, index_).ok();
}

bool CalibrationMotionCheck::armOnlyFree(const JointVector& from, const JointVector& to) const {
  return validator_.validate({from, to}, none_).ok();
}

std::optional<std::vector<JointVector>> CalibrationMotionCheck::leg(const JointVector& from,
                                                                    const JointVector& to) const {
  if (straightFree(from, to)) return std::vector<JointVector>{from, to};
  // The flange on a straight line in Cartesian space (rotation slerped), on the IK branch nearest to the previous
  // waypoint: no large joint swings. Every step checked like a straight move.
  constexpr double kStepM = 0.02, kStepRad = 5.0 * kDegToRad, kMaxJointStepRad = 0.35;
  const UrKinematics kinematics;
  const Isometry A = kinematics.forward(from), B = kinematics.forward(to);
  const Eigen::Quaterniond qa(A.linear()), qb(B.linear());
  const double length = (B.translation() - A.translation()).norm(), angle = qa.angularDistance(qb);
  const int steps = std::max(2, static_cast<int>(std::ceil(std::max(length / kStepM, angle / kStepRad))));
  std::vector<JointVector> out{from};
  for (int i = 1; i < steps; ++i) {
    const double f = static_cast<double>(i) / steps;
    Isometry T = Isometry::Identity();
    T.linear() = qa.slerp(f, qb).toRotationMatrix();
    T.translation() = A.translation() + f * (B.translation() - A.translation());
    auto solutions = kinematics.inverse(T, arm_->limits());
    if (!solutions || solutions->empty()) return std::nullopt;
    const JointVector q = *nearestSolution(*solutions, out.back());
    if ((q - out.back()).cwiseAbs().maxCoeff() > kMaxJointStepRad || !straightFree(out.back(), q)) return std::nullopt;
    out.push_back(q);
  }
  if ((to - out.back()).cwiseAbs().maxCoeff() > kMaxJointStepRad || !straightFree(out.back(), to)) return std::nullopt;
  out.push_back(to);
  return out;
}

Result<std::vector<JointVector>> CalibrationMotionCheck::path(const JointVector& from, const JointVector& to,
                                                              const JointVector& home) const {
  if (const std::string w = why(to); !w.empty()) return Error{"the goal collides: " + w};
  if (straightFree(from, to)) return std::vector<JointVector>{from, to};
  std::string planned = "";
  if (planner_) {
    auto p = planner_(from, to);
    constexpr double kEndToleranceRad = 1e-6;
    if (!p) {
      planned = "; the planner: " + p.error();
    } else if (p->size() < 2 || (p->front() - from).cwiseAbs().maxCoeff() > kEndToleranceRad ||
               (p->back() - to).cwiseAbs().maxCoeff() > kEndToleranceRad) {
      planned = "; the planner's path does not run from the start to the goal";
    } else if (const ValidationReport r = validator_.validate(*p, index_); !r.ok()) {
      planned = "; the planner's path collides (" + std::to_string(r.obstacle_collisions) + " samples touch the " +
                "fixture or the map, " + std::to_string(r.self_collisions) + " in self-collision)";
    } else {
      return *p;
    }
  }
  if (auto direct = leg(from, to)) return *direct;
  if (valid(home)) {
    auto first = leg(from, home);
    auto second = first ? leg(home, to) : std::nullopt;
    if (first && second) {
      first->insert(first->end(), second->begin() + 1, second->end());
      return *first;
    }
  }
  const ValidationReport direct = validator_.validate({from, to}, index_);
  return Error{"no collision-free move to the goal (straight in joints: " + std::to_string(direct.obstacle_collisions) +
               " samples touch the fixture or the map, " + std::to_string(direct.self_collisions) +
               " in self-collision; nor straight in Cartesian space, nor via home" + planned + ")"};
}

namespace {

/// The views a hand-eye set is chosen from.
struct HandEyeViewPool {
  std::vector<Isometry> views;     ///< every candidate camera pose
  std::vector<Isometry> flanges;   ///< the flange poses of the usable ones (board in sight, reachable, free)
  std::vector<JointVector> goals;  ///< and their joints
  int occluded = 0;                ///< candidates with the board hidden by the fixture
};

/// Many candidate views (the board well inside the image with the CAD mount); the reachable, collision-free ones
/// (IK nearest home) are the pool the best-conditioned set is taken from.
HandEyeViewPool handEyeViewPool(const GuidedRoutineContext& c, const CalibrationFixture& fixture,
                                const GuidedRoutineConfig& config, const PinholeIntrinsics& intrinsics) {
  const FixtureChessboard& board = *fixture.chessboard;
  const UrKinematics kinematics;
  HandEyeViewRanges ranges;
  ranges.min_distance_m = config.handeye_min_distance_m;
  ranges.max_distance_m = config.handeye_max_distance_m;
  ranges.min_tilt_deg = config.handeye_min_tilt_deg;
  ranges.max_tilt_deg = config.handeye_max_tilt_deg;
  ranges.max_spin_deg = config.handeye_max_spin_deg;
  HandEyeViewPool pool;
  pool.views = handEyeCandidateViews(board.spec, board.T_base_target, intrinsics, ranges, config.handeye_candidates,
                                     config.seed);
  // The other fixture objects (plates, the TCP post) must not hide the board.
  CalibrationFixture others = fixture;
  others.chessboard.reset();
  const std::vector<Eigen::Vector3d> occluders = fixtureSurfacePoints(others, config.obstacle_spacing_m);
  constexpr double kSightClearanceM = 0.02;
  for (const Isometry& T_base_camera : pool.views) {
    if (handEyeViewOccluded(board.spec, board.T_base_target, T_base_camera, occluders, kSightClearanceM)) {
      ++pool.occluded;
      continue;
    }
    const Isometry T_base_flange = T_base_camera * c.cad.T_flange_kinect.inverse();
    if (const auto q = validSolution(c, kinematics, T_base_flange, c.home)) {
      pool.flanges.push_back(T_base_flange);
      pool.goals.push_back(*q);
    }
  }
  return pool;
}

/// Where the hand-eye routine stands: the views taken (indices into the pool) and those given up on.
struct HandEyeTour {
  std::vector<size_t> visited;
  std::vector<bool> excluded;
  int rejected = 0;  ///< moves the motion check refused
  int unclean = 0;   ///< views reached without a clean board
  std::string last_error;
};

/// The view to go to next: of the best completion of the set, the one nearest the joints `now`; nullopt if none.
/// Re-selected after every view and every refused move: the views taken stay, the rest is the best completion.
std::optional<size_t> nextHandEyeView(const HandEyeViewPool& pool, const GuidedRoutineConfig& config,
                                      const HandEyeTour& tour, const JointVector& now) {
  const std::vector<size_t> chosen =
      selectHandEyeViews(pool.flanges, config.handeye_poses, tour.visited, tour.excluded);
  std::optional<size_t> next;
  for (size_t k = tour.visited.size(); k < chosen.size(); ++k) {
    const size_t i = chosen[k];
    if (!next || (pool.goals[i] - now).cwiseAbs().maxCoeff() < (pool.goals[*next] - now).cwiseAbs().maxCoeff()) {
      next = i;
    }
  }
  return next;
}

/// Moves to views of the pool until `wanted` have shown a clean board: each IR image written to `dir`, it and the
/// flange pose at rest added to `session`. A refused move or an unclean board drops that view for another.
Status takeHandEyeViews(const GuidedRoutineContext& c, const FixtureChessboard& board,
                        const GuidedRoutineConfig& config, const PinholeIntrinsics& intrinsics,
                        const HandEyeViewPool& pool, const std::string& dir, HandEyeSession& session,
                        HandEyeTour& tour) {
  const UrKinematics kinematics;
  const size_t wanted = static_cast<size_t>(config.handeye_poses);
  tour.excluded.assign(pool.flanges.size(), false);
  while (tour.visited.size() < wanted) {
    auto now = c.rig->joints();
    if (!now) return Error{now.error()};
    const std::optional<size_t> next = nextHandEyeView(pool, config, tour, *now);
    if (!next) {
      return Error{"hand-eye routine: no collision-free move to " + std::to_string(wanted - tour.visited.size()) +
                   " more views (" + std::to_string(tour.visited.size()) + " taken; last: " + tour.last_error + ")"};
    }
    auto path = c.check->path(*now, pool.goals[*next], c.home);
    if (!path) {
      tour.last_error = path.error();
      tour.excluded[*next] = true;
      ++tour.rejected;
      continue;
    }
    if (auto s = c.rig->move(*path); !s) {
      return Error{"hand-eye routine, view " + std::to_string(tour.visited.size()) + ": " + s.error()};
    }
    const size_t i = tour.visited.size();
    auto q = c.rig->jointsAtRest(config.joint_average_s);
    if (!q) return Error{q.error()};
    auto image = c.rig->irImage();
    if (!image) return Error{"hand-eye routine, view " + std::to_string(i) + ": " + image.error()};
    // The board must be seen whole and clean (something the routine does not know of may hide part of it): else
    // the view is dropped and another chosen.
    constexpr double kMaxViewReprojectionPx = 0.3;
    if (auto det = detectChessboard(*image, board.spec, intrinsics);
        !det || det->reprojection_rms_px > kMaxViewReprojectionPx) {
      tour.excluded[*next] = true;
      ++tour.unclean;
      tour.last_error = det ? "reprojection " + formatFixed(det->reprojection_rms_px) + " px" : det.error();
      continue;
    }
    tour.visited.push_back(*next);
    char name[32];
    std::snprintf(name, sizeof(name), "ir_%03zu.png", i);
    if (!cv::imwrite(dir + "/" + name, *image)) return Error{dir + "/" + name + ": cannot write"};
    session.images.push_back(name);
    session.T_base_flange.push_back(kinematics.forward(*q));
    say(c, "hand-eye: view " + std::to_string(i + 1) + "/" + std::to_string(wanted));
  }
  return Status::Ok();
}

}  // namespace

Status runGuidedHandEye(const GuidedRoutineContext& c, const CalibrationFixture& fixture,
                        const GuidedRoutineConfig& config, const std::string& dir) {
  if (!fixture.chessboard) return Error{"hand-eye routine: the fixture has no chessboard (fixture.chessboard)"};
  const FixtureChessboard& board = *fixture.chessboard;
  auto intrinsics = c.rig->irIntrinsics();
  if (!intrinsics) return Error{"hand-eye routine: " + intrinsics.error()};
  const HandEyeViewPool pool = handEyeViewPool(c, fixture, config, *intrinsics);
  const size_t wanted = static_cast<size_t>(config.handeye_poses);
  if (pool.flanges.size() < wanted) {
    return Error{"hand-eye routine: only " + std::to_string(pool.flanges.size()) + " of " +
                 std::to_string(pool.views.size()) + " candidate views are reachable and collision-free, " +
                 std::to_string(wanted) + " wanted (handeye_candidates, the fixture's chessboard pose)"};
  }
  HandEyeSession session;
  session.target = board.spec;
  session.intrinsics = *intrinsics;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  HandEyeTour tour;
  if (auto s = takeHandEyeViews(c, board, config, *intrinsics, pool, dir, session, tour); !s) return s;
  std::vector<Isometry> planned;
  for (size_t i : tour.visited) planned.push_back(pool.flanges[i]);
  say(c, "hand-eye: " + std::to_string(session.images.size()) + " IR images, chosen from " +
             std::to_string(pool.flanges.size()) + " reachable of " + std::to_string(pool.views.size()) +
             " candidate views, " + std::to_string(pool.occluded) +
             " with the board hidden by the fixture (conditioning " + formatFixed(handEyeConditioning(planned)) + "; " +
             std::to_string(tour.rejected) + " moves refused, " + std::to_string(tour.unclean) +
             " views without a clean board, replaced)");
  return writeHandEyeSession(dir, session);
}

Status runGuidedProfilometer(const GuidedRoutineContext& c, const CalibrationFixture& fixture,
                             const GuidedRoutineConfig& config, const std::string& dir) {
  if (fixture.plates.size() < 3) {
    return Error{"profilometer routine: the fixture has " + std::to_string(fixture.plates.size()) +
                 " plates; the planar constraints need at least 3 (fixture.plates)"};
  }
  const UrKinematics kinematics;
  ProfilometerSession session;
  session.initial_T_flange_scanner = c.cad.T_flange_profilometer;
  std::mt19937 rng(config.seed);
  std::uniform_real_distribution<double> tilt(0.4 * config.line_max_tilt_deg, config.line_max_tilt_deg);
  std::uniform_real_distribution<double> offset(-config.spot_offset_m, config.spot_offset_m);
  const double radius = 0.5 * fixture.plate_size_m;
  int rejected = 0, short_lines = 0;
  for (size_t k = 0; k < fixture.plates.size(); ++k) {
    const Isometry T_plate = fixturePlatePose(fixture.plates[k]);
    const Eigen::Vector3d n = T_plate.linear().col(2);
    PlateObservation plate;
    const std::vector<double> tilts = plateLineTiltsDeg(config.lines_per_plate, config.line_max_tilt_deg, rng);
    for (int j = 0; j < config.lines_per_plate; ++j) {
      bool done = false;
      for (int attempt = 0; attempt < config.max_tries_per_pose && !done; ++attempt) {
        // The planned tilt first; a replacement for a pose that fails draws another.
        const double tilt_deg = attempt == 0 ? tilts[j] : tilt(rng);
        const Eigen::Vector3d z = -tilted(n, tilt_deg * kDegToRad, (60.0 * j + 13.0 * attempt) * kDegToRad);
        Isometry T_base_scanner = Isometry::Identity();
        T_base_scanner.linear() =
            calibrationFrameWithZ(z, (180.0 * j / config.lines_per_plate + 5.0 * attempt) * kDegToRad);
        const Eigen::Vector3d spot = T_plate * Eigen::Vector3d(offset(rng), offset(rng), 0.0);
        T_base_scanner.translation() = spot - config.scan_range_m * z;
        auto now = c.rig->joints();
        if (!now) return Error{now.error()};
        const auto q = validSolution(c, kinematics, T_base_scanner * c.cad.T_flange_profilometer.inverse(), *now);
        if (!q || !c.check->path(*now, *q, c.home)) {
          ++rejected;
          continue;
        }
        if (auto s = moveChecked(c, *q); !s) {
          return Error{"profilometer routine, plate " + std::to_string(k) + ": " + s.error()};
        }
        auto reported = c.rig->jointsAtRest(config.joint_average_s);
        if (!reported) return Error{reported.error()};
        auto points = c.rig->profile();
        if (!points) return Error{"profilometer routine, plate " + std::to_string(k) + ": " + points.error()};
        ProfileSample line;
        line.T_base_flange = kinematics.forward(*reported);
        // Only the points on this plate (by the CAD mount, within the plane tolerance and the plate's inscribed
        // circle): a line may also reach a neighbouring plate or the floor.
        const Isometry T_base_scanner_cad = line.T_base_flange * c.cad.T_flange_profilometer;
        for (const Eigen::Vector3d& p : *points) {
          const Eigen::Vector3d local = T_plate.inverse() * (T_base_scanner_cad * p);
          if (std::abs(local.z()) <= config.plane_tolerance_m && local.head<2>().norm() <= radius) {
            line.points.push_back(p);
          }
        }
        if (static_cast<int>(line.points.size()) < config.min_points_per_line) {
          ++short_lines;
          continue;  // the line missed the plate: try elsewhere
        }
        plate.lines.push_back(std::move(line));
        done = true;
      }
      if (!done) {
        return Error{"profilometer routine: no line on plate " + std::to_string(k) + " for line " + std::to_string(j) +
                     " (" + std::to_string(rejected) + " poses unreachable or in collision, " +
                     std::to_string(short_lines) + " lines off the plate)"};
      }
    }
    if (static_cast<int>(k) < config.time_offset_plates) {
      auto sweeps = guidedSweepPair(c, config, T_plate, radius, static_cast<int>(k), &rejected);
      if (!sweeps) return Error{sweeps.error()};
      for (CalibrationSweep& sweep : *sweeps) session.sweeps.push_back(std::move(sweep));
    }
    say(c, "profilometer: plate " + std::to_string(k + 1) + "/" + std::to_string(fixture.plates.size()) + ", " +
               std::to_string(plate.lines.size()) + " lines");
    session.plates.push_back(std::move(plate));
  }
  say(c, "profilometer: " + std::to_string(fixture.plates.size()) + " plates x " +
             std::to_string(config.lines_per_plate) + " lines (" + std::to_string(rejected) +
             " candidate poses unreachable or in collision, " + std::to_string(short_lines) + " lines off the plate)");
  return writeProfilometerSession(dir, session);
}

Status runGuidedTcp(const GuidedRoutineContext& c, const std::vector<JointVector>& taught,
                    const GuidedRoutineConfig& config, const std::string& dir) {
  if (taught.size() < 4) {
    return Error{"TCP routine: " + std::to_string(taught.size()) +
                 " taught poses; Eq. 3 needs at least 4 (teach them with ~record_tcp_pose)"};
  }
  const UrKinematics kinematics;
  std::vector<Isometry> poses;
  for (size_t i = 0; i < taught.size(); ++i) {
    const std::string which = "TCP routine, taught pose " + std::to_string(i);
    // Above the point (the last centimetres straight down onto it) and, higher, a clear pose to move between poses.
    const Isometry T_touch = kinematics.forward(taught[i]);
    Isometry T_above = T_touch, T_clear = T_touch;
    T_above.translation().z() += config.tcp_approach_m;
    T_clear.translation().z() += kTcpClearFactor * config.tcp_approach_m;
    const auto above = validSolution(c, kinematics, T_above, taught[i]);
    if (!above) return Error{which + ": no collision-free pose " + formatFixed(config.tcp_approach_m) + " m above it"};
    const auto clear = validSolution(c, kinematics, T_clear, *above);
    if (!clear || !c.check->path(*clear, *above, c.home)) {
      return Error{which + ": no collision-free pose " + formatFixed(kTcpClearFactor * config.tcp_approach_m) +
                   " m above it"};
    }
    // The last centimetres touch the calibration post by design: checked against the arm and the chamber only.
    if (!c.check->armOnlyFree(*above, taught[i])) return Error{which + ": the approach from above collides"};
    if (auto s = moveChecked(c, *clear); !s) return Error{which + ": " + s.error()};
    if (auto s = c.rig->move({*clear, *above, taught[i]}); !s) return Error{which + ": " + s.error()};
    auto q = c.rig->jointsAtRest(config.joint_average_s);
    if (!q) return Error{q.error()};
    poses.push_back(kinematics.forward(*q));
    if (auto s = c.rig->move({*q, *above, *clear}); !s) return Error{which + ": " + s.error()};
    say(c, "tcp: pose " + std::to_string(i + 1) + "/" + std::to_string(taught.size()));
  }
  return writeTcpSession(dir, poses);
}

Result<std::vector<JointVector>> readTaughtJoints(const std::string& path) {
  auto root = loadYamlFile(path);
  if (!root) return Error{root.error()};
  YamlReader top(*root, path, "");
  YamlReader r = top.child("tcp_taught");
  const YAML::Node list = r.raw("joints_rad");
  std::vector<JointVector> out;
  if (!list || !list.IsSequence()) return Error{path + ": tcp_taught.joints_rad: expected a list of 6 joint angles"};
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string where = path + ": tcp_taught.joints_rad[" + std::to_string(i) + "]";
    if (!list[i].IsSequence() || list[i].size() != kNumJoints) return Error{where + ": expected 6 numbers"};
    JointVector q;
    try {
      for (int j = 0; j < kNumJoints; ++j) q[j] = list[i][j].as<double>();
    } catch (const YAML::Exception&) {
      return Error{where + ": expected numbers"};
    }
    if (!q.allFinite()) return Error{where + ": expected finite numbers"};
    out.push_back(q);
  }
  if (auto s = top.finish(); !s) return Error{s.error()};
  return out;
}

Status writeTaughtJoints(const std::string& path, const std::vector<JointVector>& joints) {
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
  std::ofstream os(path);
  if (!os) return Error{path + ": cannot write"};
  os << "# Joint configurations (as reported) with the probe tip on the calibration point.\ntcp_taught:\n  "
        "joints_rad:\n";
  os << std::setprecision(10);
  for (const JointVector& q : joints) {
    os << "    - [";
    for (int j = 0; j < kNumJoints; ++j) os << (j ? ", " : "") << q[j];
    os << "]\n";
  }
  if (!os) return Error{path + ": write failed"};
  return Status::Ok();
}

namespace {

InstallDecision decide(bool exists, bool readable, double old_residual, double new_residual, bool force,
                       const std::string& path, const char* unit) {
  InstallDecision d;
  if (!exists || !readable) {
    d.written = true;
    d.what = path + (exists ? ": the old file does not load; written" : ": written (no previous file)");
  } else if (new_residual <= old_residual) {
    d.written = true;
    d.what = path + ": written (residual " + formatFixed(new_residual) + " " + unit +
             " <= " + formatFixed(old_residual) + " " + unit + " of the previous file)";
  } else if (force) {
    d.written = true;
    d.what = path + ": written because forced (residual " + formatFixed(new_residual) + " " + unit + " > " +
             formatFixed(old_residual) + " " + unit + " of the previous file)";
  } else {
    d.what = path + ": kept, the previous file is better by its residual (" + formatFixed(old_residual) + " " + unit +
             " < " + formatFixed(new_residual) + " " + unit + "); force to replace it";
  }
  return d;
}

}  // namespace

Result<InstallDecision> installTcpCalibration(const TcpCalibrationFile& file, const std::string& path, bool force) {
  const bool exists = std::filesystem::exists(path);
  auto old = exists ? loadTcpCalibration(path) : Result<TcpCalibrationFile>(Error{"none"});
  InstallDecision d =
      decide(exists, old.ok(), old ? old->residual_rms_mm : 0.0, file.residual_rms_mm, force, path, "mm");
  if (d.written) {
    if (auto s = writeTcpCalibration(file, path); !s) return Error{s.error()};
  }
  return d;
}

Result<InstallDecision> installMountCalibration(const MountCalibrationFile& file, const std::string& section,
                                                const std::string& path, bool force) {
  const bool exists = std::filesystem::exists(path);
  auto old = exists ? loadMountCalibration(path, section) : Result<MountCalibrationFile>(Error{"none"});
  InstallDecision d = decide(exists, old.ok(), old ? old->residual_mm : 0.0, file.residual_mm, force, path, "mm");
  if (d.written) {
    if (auto s = writeMountCalibration(file, section, path); !s) return Error{s.error()};
  }
  return d;
}

}  // namespace leaf_probe
