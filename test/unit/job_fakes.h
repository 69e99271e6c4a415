// Fakes for the stages of a probing job (ProbeJob): a UR10 arm with a few boxes whose frames are the job's own
// kinematics (UrKinematics::ur10), hardware that records every call and returns scripted sweeps and views, and a
// planner that answers straight joint-space lines or "unavailable". Known, simple geometry so that tests can reason
// about what each stage decides.
#pragma once

#include <deque>
#include <functional>
#include <string>
#include <vector>

#include "leaf_probe/planning/arm_model.h"
#include "leaf_probe/probing/chamber_hardware.h"
#include "leaf_probe/probing/motion_planner.h"
#include "leaf_probe/robot/ur_kinematics.h"

namespace leaf_probe {
namespace job_fakes {

/// UR10 frames, boxes on the forearm, the wrist and the flange; self-collision = a box corner below the floor.
class FakeArm : public ArmModel {
 public:
  explicit FakeArm(double floor_z_m = -0.3) : floor_z_(floor_z_m) {
    limits_.lower = JointVector::Constant(-2.0 * M_PI);
    limits_.upper = JointVector::Constant(2.0 * M_PI);
    addBox(3, {0.286, 0.0, 0.0}, {0.25, 0.04, 0.04});  // forearm (away from the wrist)
    addBox(5, {0.0, 0.0, 0.0}, {0.04, 0.04, 0.05});    // wrist
    addBox(6, {0.0, 0.0, 0.03}, {0.03, 0.03, 0.03});   // flange and tool, 6 cm along the flange z
    identity_ = "fake-arm";
  }
  std::array<Isometry, kNumFrames> framesInBase(const JointVector& q) const override {
    return kinematics_.forwardAll(q);
  }
  const std::vector<ArmBox>& boxes() const override { return boxes_; }
  bool inSelfCollision(const JointVector& q) const override {
    std::vector<Obb> b;
    boxesInBase(q, b);
    return inSelfCollision(b);
  }
  bool inSelfCollision(const std::vector<Obb>& b) const override {
    for (const Obb& box : b) {
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d s((c & 1) ? 1.0 : -1.0, (c & 2) ? 1.0 : -1.0, (c & 4) ? 1.0 : -1.0);
        if ((box.center + box.axes * s.cwiseProduct(box.half_extents_m)).z() < floor_z_) return true;
      }
    }
    return false;
  }
  const JointLimits& limits() const override { return limits_; }
  const std::string& identity() const override { return identity_; }

 private:
  void addBox(int frame, Eigen::Vector3d center, Eigen::Vector3d half) {
    ArmBox b;
    b.frame = frame;
    b.box_in_frame.center = center;
    b.box_in_frame.half_extents_m = half;
    boxes_.push_back(b);
  }
  UrKinematics kinematics_;
  double floor_z_;
  JointLimits limits_;
  std::vector<ArmBox> boxes_;
  std::string identity_;
};

/// The flange at (0.49, 0.164, 0.614) m pointing down: a comfortable home over the plants of the tests.
inline JointVector homeJoints() {
  JointVector q;
  q << M_PI, -1.9, 1.9, -1.57, -1.57, 0.0;
  return q;
}

/// Answers every query with the straight joint-space line (direct), or as `answer` says; records the queries and
/// the obstacle points it was given.
class FakePlanner : public MotionPlanner {
 public:
  std::function<PlanResult(const JointVector&, const JointVector&)> answer;
  bool unavailable = false;  ///< every plan() is kPlannerUnavailable
  bool fail_set = false;     ///< setObstaclePoints fails (the planner node cannot be reached)
  std::vector<std::pair<JointVector, JointVector>> queries;
  std::vector<size_t> obstacle_sets;  ///< sizes given to setObstaclePoints, in order

  Status clearOccupancy() override { return Status::Ok(); }
  Result<PointInsertStats> addObstaclePoints(const std::vector<Eigen::Vector3d>& points) override {
    obstacle_sets.push_back(points.size());
    return PointInsertStats{};
  }
  Result<PointInsertStats> setObstaclePoints(const std::vector<Eigen::Vector3d>& points) override {
    if (fail_set) return Error{"no answer from the planner node"};
    obstacle_sets.push_back(points.size());
    return PointInsertStats{};
  }
  PlanResult plan(const JointVector& start, const JointVector& goal) override {
    queries.emplace_back(start, goal);
    if (unavailable) {
      PlanResult r;
      r.status = PlanStatus::kPlannerUnavailable;
      r.message = "the planner node does not answer";
      return r;
    }
    if (answer) return answer(start, goal);
    return straight(start, goal);
  }
  static PlanResult straight(const JointVector& start, const JointVector& goal) {
    PlanResult r;
    r.status = PlanStatus::kSuccess;
    r.direct = true;
    r.path = {start, goal};
    r.total_ms = 0.1;
    return r;
  }
};

/// Records every call; executing a path puts the arm at its last waypoint; a sweep moves the flange along its line
/// and returns the next scripted scan, or by default one that observed the whole line (points on a plane at
/// `canopy_z_m` under it).
class FakeChamberHardware : public ChamberHardware {
 public:
  explicit FakeChamberHardware(JointVector q = homeJoints()) : q_(q) {}

  struct Sweep {
    SweepMotion motion;
    CropBox crop;
  };
  std::vector<std::vector<JointVector>> paths;
  std::vector<PathKind> kinds;
  std::vector<Sweep> sweeps;
  int measurements = 0;
  std::deque<MapView> views;  ///< captureView() pops these
  /// Given the sweep, the scan to return; unset: fullSweep(). Called once per sweep, in order.
  std::function<SweepScan(const SweepMotion&, size_t sweep_index)> scripted_sweep;
  int fail_execute_after = -1;  ///< executePath fails once this many paths have been executed
  double canopy_z_m = 0.25;
  Isometry T_flange_scanner = Isometry::Identity();

  JointVector joints() const override { return q_; }
  Status executePath(const std::vector<JointVector>& path, PathKind kind) override {
    if (fail_execute_after >= 0 && static_cast<int>(paths.size()) >= fail_execute_after) {
      return Error{"protective stop"};
    }
    if (path.empty() || (path.front() - q_).cwiseAbs().maxCoeff() > 1e-6) return Error{"path does not start here"};
    paths.push_back(path);
    kinds.push_back(kind);
    q_ = path.back();
    return Status::Ok();
  }
  Result<MapView> captureView() override {
    if (views.empty()) return Error{"no view scripted"};
    MapView v = views.front();
    views.pop_front();
    return v;
  }
  Status newMap() override {
    ++new_maps;
    return Status::Ok();
  }
  int new_maps = 0;
  Result<SweepScan> sweep(const SweepMotion& motion, const CropBox& crop) override {
    sweeps.push_back({motion, crop});
    SweepScan scan = scripted_sweep ? scripted_sweep(motion, sweeps.size() - 1) : fullSweep(motion);
    // The flange ends the line length_m further on.
    Isometry T_end = motion.T_base_flange_start;
    T_end.pretranslate(motion.length_m * motion.direction_base.normalized());
    if (auto solutions = kinematics_.inverse(T_end)) q_ = *nearestSolution(*solutions, q_);
    return scan;
  }
  Result<InstrumentReading> measure(const ProbeSpec&, const ReadingRequest& request) override {
    ++measurements;
    requests.push_back(request);
    if (instrument_fails) return Error{"no answer within 30 s"};
    InstrumentReading r;
    r.instrument = "fake";
    r.scalars.push_back({"index", 1.0, "1"});
    return r;
  }
  bool instrument_fails = false;         ///< every reading times out
  std::vector<ReadingRequest> requests;  ///< what the instrument was asked, in order
  void abort() override {}

  /// The scanner origin along the sweep, `s_m` from its start.
  Eigen::Vector3d scannerAt(const SweepMotion& motion, double s_m) const {
    return (motion.T_base_flange_start * T_flange_scanner).translation() + s_m * motion.direction_base.normalized();
  }
  /// Lines every 1 mm over [from_m, to_m] of the sweep (scanner origins), each with points across +-5 cm.
  SweepScan linesOver(const SweepMotion& motion, double from_m, double to_m) const {
    SweepScan scan;
    const Eigen::Vector3d across = motion.direction_base.normalized().cross(Eigen::Vector3d::UnitZ());
    for (double s = from_m; s <= to_m + 1e-9; s += 0.001) {
      const Eigen::Vector3d o = scannerAt(motion, s);
      for (double a = -0.05; a <= 0.05 + 1e-9; a += 0.005) {
        const Eigen::Vector3d p(o.x() + a * across.x(), o.y() + a * across.y(), canopy_z_m);
        scan.points.push_back(p.cast<float>());
      }
      ++scan.lines;
    }
    scan.covered.push_back({scannerAt(motion, from_m), scannerAt(motion, to_m)});
    return scan;
  }
  SweepScan fullSweep(const SweepMotion& motion) const { return linesOver(motion, 0.0, motion.length_m); }
  /// As fullSweep, without the lines over [gap_from_m, gap_to_m].
  SweepScan sweepWithGap(const SweepMotion& motion, double gap_from_m, double gap_to_m) const {
    SweepScan a = linesOver(motion, 0.0, gap_from_m);
    SweepScan b = linesOver(motion, gap_to_m, motion.length_m);
    a.points.insert(a.points.end(), b.points.begin(), b.points.end());
    a.lines += b.lines;
    a.covered.insert(a.covered.end(), b.covered.begin(), b.covered.end());
    a.missing_lines = static_cast<size_t>((gap_to_m - gap_from_m) / 0.001);
    return a;
  }

 private:
  JointVector q_;
  UrKinematics kinematics_;
};

}  // namespace job_fakes
}  // namespace leaf_probe
