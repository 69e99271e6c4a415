#include "leaf_probe/probing/arm_motion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "leaf_probe/common/format.h"
#include "leaf_probe/planning/motion_time.h"

namespace leaf_probe {

namespace {

constexpr int kFlangeFrame = 6;  // DH frame 6 = flange
constexpr double kStraightLineStepM = 0.005;
constexpr double kMaxLineJointStepRad = 0.2;  // larger jumps between samples mean an IK branch switch
// A sweep starts and ends with the arm's boxes this far apart (and from the walls): the arm reaches the ends within
// encoder and controller error, and a sweep ending a hair inside self-collision leaves the planner no start.
constexpr double kSweepSelfClearanceM = 0.002;

bool differs(const JointVector& a, const JointVector& b) { return (a - b).cwiseAbs().maxCoeff() > 1e-9; }

}  // namespace

ArmMotion::ArmMotion(const ProbeJobConfig& config, const ArmModel& arm, const Eigen::Vector3d& tip_in_flange_m,
                     MotionPlanner& planner, ChamberHardware& hardware, JobEvents& events)
    : config_(config),
      arm_(arm),
      tip_in_flange_m_(tip_in_flange_m),
      planner_(planner),
      hardware_(hardware),
      events_(events),
      validator_(arm) {
  setObstacles({});
}

void ArmMotion::setObstacles(const std::vector<Eigen::Vector3d>& points) {
  obstacles_ = points;
  obstacle_index_ = std::make_unique<ObstaclePoints>(obstacles_);
  // Only the cells that differ change (a new view adds cells, the fused scans free some and add others), so the
  // planner keeps its checked segments elsewhere. A failure (the planner node cannot be reached) makes the planner
  // refuse every plan until the next rebuild.
  if (auto set = planner_.setObstaclePoints(obstacles_); !set) {
    events_.warn("the planner's occupancy could not be set: " + set.error());
  }
}

bool ArmMotion::isValid(const JointVector& q) const { return isValidKeeping(q, 0.0); }

bool ArmMotion::isValidAtLeaf(const JointVector& q) const { return isValidKeeping(q, config_.probe_self_clearance_m); }

bool ArmMotion::isValidKeeping(const JointVector& q, double self_clearance_m) const {
  if (arm_.inSelfCollision(q)) return false;
  std::vector<Obb> boxes;
  arm_.boxesInBase(q, boxes);
  if (self_clearance_m > 0.0) {
    // Each box grown by half the clearance: two of them then stay the whole clearance apart.
    std::vector<Obb> grown = boxes;
    for (Obb& box : grown) box.half_extents_m.array() += 0.5 * self_clearance_m;
    if (arm_.inSelfCollision(grown)) return false;
  }
  for (Obb& box : boxes) {
    // Points sample the surfaces; a box can graze a surface between samples, so the test keeps a clearance of
    // about the point spacing.
    box.half_extents_m.array() += config_.clearance_m;
    if (obstacle_index_->anyInside(box)) return false;
  }
  return true;
}

std::string ArmMotion::describeCollision(const JointVector& q) const {
  if (arm_.inSelfCollision(q)) {
    const std::string detail = arm_.describeSelfCollision(q);
    return detail.empty() ? "self-collision or collision with the chamber walls" : detail;
  }
  std::vector<Obb> boxes;
  arm_.boxesInBase(q, boxes);
  for (size_t b = 0; b < boxes.size(); ++b) {
    boxes[b].half_extents_m.array() += config_.clearance_m;  // as isValid tests
    if (const auto p = obstacle_index_->firstInside(boxes[b])) {
      return "the box on DH frame " + std::to_string(arm_.boxes()[b].frame) + " comes within " +
             formatFixed(config_.clearance_m * 1e3, 0) + " mm of the map point (" + formatFixed(p->x()) + ", " +
             formatFixed(p->y()) + ", " + formatFixed(p->z()) + ")";
    }
  }
  return "no collision";
}

double ArmMotion::toolTravel(const std::vector<JointVector>& path) const {
  return pointTravel(arm_, path, kFlangeFrame, tip_in_flange_m_);
}

double ArmMotion::pathCost(const std::vector<JointVector>& path) const {
  return pathTime(path, config_.motion) + config_.order_tip_weight_s_per_m * toolTravel(path);
}

bool ArmMotion::awayFromHome(const JointVector& start, const JointVector& goal) const {
  return differs(start, home_) && differs(goal, home_);
}

PlannedMove ArmMotion::planMove(const JointVector& goal) {
  PlannedMove move;
  const JointVector start = hardware_.joints();
  move.plan = planner_.plan(start, goal);
  if (move.plan.status == PlanStatus::kPlannerUnavailable) {
    // Not a verdict about this move: every later query would fail the same way, so the job stops on it.
    planner_error_ = move.plan.message;
    move.error = std::string(toString(move.plan.status)) + ": " + move.plan.message;
    return move;
  }
  const bool not_connected =
      move.plan.status == PlanStatus::kStartNotConnected || move.plan.status == PlanStatus::kGoalNotConnected;
  const bool long_move = move.plan.ok() && toolTravel(move.plan.path) > config_.long_move_m;
  // A roadmap path with stops between two poses near the canopy (the conservative grid refuses the straight move)
  // is often slower than lifting the tool, crossing and lowering it.
  const bool many_stops = move.plan.ok() && !move.plan.direct && move.plan.path.size() > 3;
  if ((not_connected || long_move || many_stops) && awayFromHome(start, goal)) tryOverTheTop(start, goal, move);
  if (!move.plan.ok() && not_connected && awayFromHome(start, goal)) tryViaHome(start, goal, move);
  if (!move.plan.ok()) {
    move.error = std::string(toString(move.plan.status)) + ": " + move.plan.message;
    return move;
  }
  // Independent check against the points themselves, not the planner's grid.
  const ValidationReport report = validator_.validate(move.plan.path, *obstacle_index_);
  if (!report.ok()) {
    ++validator_rejections_;
    move.error = "validator rejected the planned path (" + std::to_string(report.obstacle_collisions) +
                 " samples touch obstacle points, " + std::to_string(report.self_collisions) + " in self-collision)";
    return move;
  }
  move.path = move.plan.path;
  return move;
}

void ArmMotion::tryOverTheTop(const JointVector& start, const JointVector& goal, PlannedMove& move) {
  // Two poses outside the roadmap's ranges (another IK branch) are often close to each other, while the roadmap
  // path between them swings the arm through its own region: try over the top, the tool lifted straight up at
  // both ends, each of the three legs planned (usually direct); it replaces the path when its cost is lower.
  constexpr double kLiftsM[] = {0.10, 0.20};
  constexpr double kMaxLiftJointStepRad = 0.5;  // larger: the lifted pose is on another branch
  const auto cost = [&](const PlanResult& p) {
    return p.ok() ? pathCost(p.path) : std::numeric_limits<double>::infinity();
  };
  auto lifted = [&](const JointVector& q, double h) -> std::optional<JointVector> {
    Isometry T = kinematics_.forward(q);
    T.translation().z() += h;
    auto solutions = kinematics_.inverse(T, arm_.limits());
    if (!solutions) return std::nullopt;
    auto up = nearestSolution(*solutions, q);
    if (!up || (*up - q).cwiseAbs().maxCoeff() > kMaxLiftJointStepRad || !isValid(*up)) return std::nullopt;
    return up;
  };
  for (double h : kLiftsM) {
    const auto start_up = lifted(start, h), goal_up = lifted(goal, h);
    if (!start_up || !goal_up) continue;
    PlanResult legs[3] = {planner_.plan(start, *start_up), planner_.plan(*start_up, *goal_up),
                          planner_.plan(*goal_up, goal)};
    PlanResult over = legs[0];
    over.total_ms += move.plan.total_ms;
    bool ok = legs[0].ok();
    for (int i = 1; i < 3 && ok; ++i) {
      ok = legs[i].ok();
      if (!ok) break;
      over.path.insert(over.path.end(), legs[i].path.begin() + 1, legs[i].path.end());
      over.connect_ms += legs[i].connect_ms;
      over.search_ms += legs[i].search_ms;
      over.smoothing_ms += legs[i].smoothing_ms;
      over.total_ms += legs[i].total_ms;
    }
    if (!ok) continue;
    over.direct = false;
    over.detour = PlanDetour::kOverTheTop;
    over.message = "over the top";
    if (cost(over) < cost(move.plan)) {
      move.plan = over;
    } else if (move.plan.ok()) {
      move.plan.total_ms = over.total_ms;  // the time spent on the alternative counts
    }
  }
}

void ArmMotion::tryViaHome(const JointVector& start, const JointVector& goal, PlannedMove& move) {
  // Poses outside the roadmap's sampling ranges (imaging views, sweeps) may not reach it directly; home is
  // collision-free and well connected, so go through it.
  PlanResult to_home = planner_.plan(start, home_);
  PlanResult from_home = planner_.plan(home_, goal);
  if (!to_home.ok() || !from_home.ok()) return;
  PlanResult via = to_home;
  via.path.insert(via.path.end(), from_home.path.begin() + 1, from_home.path.end());
  via.connect_ms += from_home.connect_ms;
  via.search_ms += from_home.search_ms;
  via.smoothing_ms += from_home.smoothing_ms;
  via.total_ms += from_home.total_ms + move.plan.total_ms;
  via.direct = false;
  via.detour = PlanDetour::kViaHome;
  via.message = "via home";
  move.plan = via;
}

Status ArmMotion::execute(const std::vector<JointVector>& path, const std::string& what, PathKind kind) {
  if (events_.hooks().executing) events_.hooks().executing(path, what);
  robot_motion_s_ += pathTime(path, config_.motion);
  Status status = hardware_.executePath(path, kind);
  if (!status) {
    execution_failed_ = true;
    trail_.clear();
    planned_path_.clear();
  } else if (kind == PathKind::kPlanned && !path.empty()) {
    trail_.assign(1, path.back());
    planned_path_ = path;
  } else {
    extendTrail(path);
  }
  return status;
}

namespace {
// Two joint vectors this close are the same pose (the measured joints scatter by encoder noise).
constexpr double kSameJointsRad = 1e-2;
}  // namespace

void ArmMotion::extendTrail(const std::vector<JointVector>& path) {
  // A motion that does not start where the trail ends (an unrecorded move) leaves no known way back.
  if (trail_.empty() || path.empty()) return;
  if ((path.front() - trail_.back()).cwiseAbs().maxCoeff() > kSameJointsRad) {
    trail_.clear();
    return;
  }
  trail_.insert(trail_.end(), path.begin() + 1, path.end());
}

std::vector<JointVector> ArmMotion::wayBackToPlannedEnd(const JointVector& q) const {
  if (trail_.empty() || (trail_.back() - q).cwiseAbs().maxCoeff() > kSameJointsRad) return {};
  // Backwards, each waypoint replaced by its first visit: a retreat that undid its approach (the same waypoints
  // reversed) is not gone over again, down to the leaf and up.
  const auto same = [](const JointVector& a, const JointVector& b) { return (a - b).cwiseAbs().maxCoeff() < 1e-9; };
  std::vector<JointVector> back;
  size_t i = trail_.size() - 1;
  while (true) {
    size_t first = i;
    for (size_t k = 0; k < i; ++k) {
      if (same(trail_[k], trail_[i])) {
        first = k;
        break;
      }
    }
    back.push_back(trail_[first]);
    if (first == 0) break;
    i = first - 1;
  }
  back.front() = q;  // from where the arm is (the measured joints)
  return back;
}

bool ArmMotion::backToPlannedPose(const std::string& stage) {
  const JointVector q = hardware_.joints();
  const std::vector<JointVector> back = wayBackToPlannedEnd(q);
  if (back.size() < 2) return false;
  for (const JointVector& w : back) {
    if (!isValid(w)) {
      events_.say(stage + ": the way back to the last planned pose now collides: " + describeCollision(w));
      return false;
    }
  }
  events_.say(stage + ": the planner does not connect the arm's pose to its roadmap; going back the way it came (" +
              formatFixed(toolTravel(back), 2) + " m of tool travel) to where it last planned to");
  if (!execute(back, "back the way it came", PathKind::kDense)) return false;
  trail_.assign(1, back.back());
  return true;
}

bool ArmMotion::backUntilPlannable(const JointVector& goal, const std::string& stage) {
  const JointVector q = hardware_.joints();
  if (trail_.empty() || planned_path_.size() < 2 ||
      (planned_path_.back() - trail_.front()).cwiseAbs().maxCoeff() > kSameJointsRad) {
    return false;
  }
  const std::vector<JointVector> dense = wayBackToPlannedEnd(q);
  if (dense.empty()) return false;
  for (const JointVector& w : dense) {
    if (!isValid(w)) return false;
  }
  // The planned path backwards, waypoint by waypoint: the first one the planner plans on from (a query each) ends it.
  std::vector<JointVector> planned{planned_path_.back()};
  for (size_t i = planned_path_.size() - 1; i-- > 0;) {
    planned.push_back(planned_path_[i]);
    if (!planner_.plan(planned.back(), goal).ok()) continue;
    if (!validator_.validate(planned, *obstacle_index_).ok()) return false;
    events_.say(stage + ": the planner does not connect the arm's pose to its roadmap; going back the way it came (" +
                formatFixed(toolTravel(dense) + toolTravel(planned), 2) +
                " m of tool travel) to a waypoint it plans on from");
    if (dense.size() > 1 && !execute(dense, "back the way it came", PathKind::kDense)) return false;
    return static_cast<bool>(execute(planned, "back the way it came", PathKind::kPlanned));
  }
  return false;
}

std::optional<JointVector> ArmMotion::nearestValidSolution(
    const std::vector<Isometry>& T_base_flange_candidates) const {
  const JointVector reference = hardware_.joints();
  std::optional<JointVector> best;
  double best_distance = std::numeric_limits<double>::infinity();
  for (const Isometry& T : T_base_flange_candidates) {
    auto solutions = kinematics_.inverse(T, arm_.limits());
    if (!solutions) continue;
    for (const JointVector& q : *solutions) {
      const double d = (q - reference).cwiseAbs().sum();
      if (d < best_distance && isValid(q)) {
        best = q;
        best_distance = d;
      }
    }
  }
  return best;
}

Status ArmMotion::checkStraightLine(const JointVector& q_start, double length_m, const Eigen::Vector3d& direction,
                                    bool* geometric, std::vector<JointVector>* path) const {
  if (geometric) *geometric = false;
  if (path) path->assign(1, q_start);
  std::vector<Obb> boxes;
  const auto near_self = [&](const JointVector& q) {
    arm_.boxesInBase(q, boxes);
    for (Obb& box : boxes) box.half_extents_m.array() += 0.5 * kSweepSelfClearanceM;
    return arm_.inSelfCollision(boxes);
  };
  if (!path && near_self(q_start)) {  // a lift (path wanted) starts where the arm already is
    if (geometric) *geometric = true;
    return Error{"the sweep start is within " + formatFixed(kSweepSelfClearanceM * 1e3, 0) + " mm of self-collision"};
  }
  const Isometry T_start = kinematics_.forward(q_start);
  const int samples = std::max(2, static_cast<int>(std::ceil(length_m / kStraightLineStepM)));
  JointVector q_previous = q_start;
  for (int i = 1; i <= samples; ++i) {
    Isometry T = T_start;
    T.pretranslate(length_m * i / samples * direction);
    auto solutions = kinematics_.inverse(T, arm_.limits());
    if (!solutions) return Error{"sweep line leaves the workspace"};
    const JointVector q = *nearestSolution(*solutions, q_previous);
    if ((q - q_previous).cwiseAbs().maxCoeff() > kMaxLineJointStepRad) {
      return Error{"sweep line passes a singularity " + formatFixed(length_m * i / samples, 2) + " m along"};
    }
    if (!isValid(q)) {
      if (geometric) *geometric = true;
      return Error{"sweep line collides " + formatFixed(length_m * i / samples, 2) +
                   " m along: " + describeCollision(q)};
    }
    if (i == samples && near_self(q)) {
      if (geometric) *geometric = true;
      return Error{"the sweep ends within " + formatFixed(kSweepSelfClearanceM * 1e3, 0) + " mm of self-collision"};
    }
    if (path) path->push_back(q);
    q_previous = q;
  }
  return Status::Ok();
}

bool ArmMotion::liftTool(const std::string& stage) {
  const Result<bool> lifted = moveToolStraight(Eigen::Vector3d::UnitZ(), {0.10, 0.20, 0.05}, stage, "lifting the tool");
  return lifted.ok() && *lifted;
}

Result<bool> ArmMotion::moveToolStraight(const Eigen::Vector3d& direction, const std::vector<double>& lengths_m,
                                         const std::string& stage, const std::string& what, const std::string& where) {
  const JointVector q = hardware_.joints();
  for (double length : lengths_m) {
    const std::string motion = what + " " + formatFixed(length, 2) + " m" + where;
    std::vector<JointVector> path;
    if (auto line = checkStraightLine(q, length, direction, nullptr, &path); !line) {
      events_.say(stage + ": " + motion + " is not possible: " + line.error());
      continue;
    }
    events_.say(stage + ": the planner does not connect the arm's pose to its roadmap; " + motion);
    if (auto status = execute(path, motion, PathKind::kDense); !status) return status.failure();
    return true;
  }
  return false;
}

Status ArmMotion::returnHome() {
  PlannedMove back = planMove(home_);
  if (plannerUnavailable()) return Error{"the arm stays where it is: " + back.error};
  // The last retreat can end where a small roadmap does not reach (close to the canopy): lift the tool straight up,
  // as after a sweep, and plan again.
  if (!back.ok() && back.startCutOff() && (backToPlannedPose("home") || liftTool("home"))) {
    back = planMove(home_);
    if (plannerUnavailable()) return Error{"the arm stays where it is: " + back.error};
  }
  // Still cut off: back the way it came, to a waypoint of the last planned path from which home is planned.
  if (!back.ok() && back.startCutOff() && !executionFailed() && backUntilPlannable(home_, "home")) {
    back = planMove(home_);
    if (plannerUnavailable()) return Error{"the arm stays where it is: " + back.error};
  }
  if (!back.ok()) {
    events_.warn("no path back home: " + back.error);
    return Status::Ok();
  }
  return execute(back.path, "return home");
}

}  // namespace leaf_probe
