#include "leaf_probe/probing/probe_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>
#include <sstream>
#include <unordered_set>

#include <pcl/io/pcd_io.h>

#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/probing/job_report.h"
#include "leaf_probe/probing/segmentation_export.h"

namespace leaf_probe {

namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr int kFlangeFrame = 6;  // DH frame 6 = flange
constexpr int kElbowFrame = 2;   // DH frame 2 sits at the elbow joint
constexpr int kViewRotations = 12;
constexpr int kScanRotations = 2;  // the line may run either way along y
constexpr double kSweepCheckStepM = 0.005;
constexpr int kMaxStartsToPlan = 8;            // sweep starts (IK branches) tried with the planner before giving up
constexpr double kMaxSweepJointStepRad = 0.2;  // larger jumps between samples mean an IK branch switch
// A sweep starts and ends with the arm's boxes this far apart (and from the walls): the arm reaches the ends within
// encoder and controller error, and a sweep ending a hair inside self-collision leaves the planner no start.
constexpr double kSweepSelfClearanceM = 0.002;

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

std::string fmt(double v, int precision = 3) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(precision);
  os << v;
  return os.str();
}

Eigen::Vector3d readVector3(YamlReader& r, const std::string& key, const Eigen::Vector3d& fallback) {
  std::array<double, 3> v{fallback.x(), fallback.y(), fallback.z()};
  r.read(key, v);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

/// Camera pose looking from `eye` at `target` (optical frame: z forward), rolled by `roll_rad` about z.
Isometry lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll_rad) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d helper = std::abs(z.z()) < 0.95 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d x0 = helper.cross(z).normalized();
  const Eigen::Vector3d x = Eigen::AngleAxisd(roll_rad, z) * x0;
  Isometry T = Isometry::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

}  // namespace

Result<ProbeJobConfig> loadProbeJobConfig(const YAML::Node& root, const std::string& file) {
  ProbeJobConfig c;
  YamlReader top(root, file, "");
  YamlReader r = top.child("job");
  r.read("num_plants", c.num_plants, 1, 64);
  r.read("probe", c.probe);
  r.read("max_candidates_per_segment", c.max_candidates_per_segment, 1, 1000);
  r.read("probes_per_segment", c.probes_per_segment, 1, 1000);
  r.read("poses_per_candidate", c.poses_per_candidate, 1, 100);

  YamlReader mapping = r.child("mapping");
  readChamberMapperConfig(mapping, c.mapper);
  YAML::Node views = mapping.raw("views");
  if (!views || !views.IsSequence() || views.size() == 0) {
    mapping.fail("views", "expected a list of {eye_m: [x, y, z], target_m: [x, y, z]}");
  } else {
    for (size_t i = 0; i < views.size(); ++i) {
      YamlReader v(views[i], file, "job.mapping.views[" + std::to_string(i) + "]");
      ImagingView view;
      view.eye_m = readVector3(v, "eye_m", view.eye_m);
      view.target_m = readVector3(v, "target_m", view.target_m);
      if ((view.target_m - view.eye_m).norm() < 0.1) v.fail("target_m", "must be at least 0.1 m from eye_m");
      if (auto status = v.finish(); !status) return Error{status.error()};
      c.views.push_back(view);
    }
  }

  YamlReader plants = r.child("plant_separation");
  c.plants.crop_min_m = readVector3(plants, "crop_min_m", c.plants.crop_min_m);
  c.plants.crop_max_m = readVector3(plants, "crop_max_m", c.plants.crop_max_m);
  plants.read("kmeans_attempts", c.plants.kmeans_attempts, 1, 100);
  plants.read("min_points_per_plant", c.plants.min_points_per_plant, 1, 1000000);
  plants.read("seed", c.plants.seed);
  plants.read("max_kmeans_points", c.plants.max_kmeans_points, 100, 10000000);
  plants.read("box_quantile", c.plants.box_quantile, 0.5, 1.0);
  plants.read("separation_gap_m", c.plants.separation_gap_m, 0.002, 0.5);
  plants.read("top_view", c.plants.top_view);

  YamlReader scan = r.child("scanning");
  scan.read("canopy_range_m", c.scan_canopy_range_m, 0.155, 0.445);
  scan.read("max_canopy_range_m", c.scan_max_canopy_range_m, 0.155, 0.445);
  scan.read("raise_step_m", c.scan_raise_step_m, 0.005, 0.2);
  if (c.scan_max_canopy_range_m < c.scan_canopy_range_m) {
    scan.fail("max_canopy_range_m", "must be at least canopy_range_m (" + std::to_string(c.scan_canopy_range_m) + ")");
  }
  scan.read("speed_mps", c.scan_speed_mps, 0.001, 1.0);
  scan.read("accel_mps2", c.scan_accel_mps2, 0.01, 10.0);
  scan.read("margin_m", c.scan_margin_m, 0.0, 0.5);
  scan.read("line_coverage_m", c.scan_line_coverage_m, 0.02, 0.24);
  scan.read("max_missing_fraction", c.scan_max_missing_fraction, 0.0, 1.0);
  scan.read("sweep_retries", c.scan_sweep_retries, 0, 10);
  scan.read("fusion_radius_m", c.fusion_radius_m, 0.001, 0.2);
  scan.read("unobserved_lattice_m", c.coverage.lattice_m, 0.002, 0.05);
  scan.read("unobserved_top_margin_m", c.coverage.top_margin_m, 0.0, 0.2);

  YamlReader pose = r.child("pose_search");
  pose.read("rotation_step_deg", c.pose_search.rotation_step_deg, 1.0, 180.0);
  pose.read("tilt_azimuth_step_deg", c.pose_search.tilt_azimuth_step_deg, 1.0, 360.0);
  pose.read("approach_distance_m", c.pose_search.approach_distance_m, 0.0, 0.5);
  pose.read("approach_step_m", c.pose_search.approach_step_m, 0.0005, 0.05);
  r.read("clearance_m", c.clearance_m, 0.0, 0.05);
  pose.read("max_wrist_rotation_rad", c.pose_search.max_wrist_rotation_rad, 0.1, 2.0 * M_PI);
  pose.read("motion_time_weight_m_per_s", c.pose_search.motion_time_weight_m_per_s, 0.0, 100.0);

  std::string order = toString(c.order);
  r.readEnum("order", order, {"paper", "shortest"});
  if (auto kind = visitOrderFromString(order)) c.order = *kind;
  r.read("order_time_limit_ms", c.order_time_limit_ms, 0.0, 60000.0);
  r.read("order_tip_weight_s_per_m", c.order_tip_weight_s_per_m, 0.0, 100.0);
  r.read("order_choices_per_target", c.order_choices_per_target, 1, 100);
  r.read("order_choice_separation_rad", c.order_choice_separation_rad, 0.0, M_PI);
  r.read("order_candidates_per_target", c.order_candidates_per_target, 1, 100);
  r.read("long_move_m", c.long_move_m, 0.0, 100.0);
  YamlReader motion = r.child("motion");
  std::array<double, kNumJoints> speed, accel;
  for (int j = 0; j < kNumJoints; ++j) {
    speed[j] = c.motion.max_speed_rad_s[j];
    accel[j] = c.motion.max_acceleration_rad_s2[j];
  }
  motion.read("max_joint_speed_rad_s", speed);
  motion.read("max_joint_acceleration_rad_s2", accel);
  motion.read("dense_step_rad", c.motion.dense_step_rad, 0.0, 1.0);
  for (int j = 0; j < kNumJoints; ++j) {
    c.motion.max_speed_rad_s[j] = speed[j];
    c.motion.max_acceleration_rad_s2[j] = accel[j];
  }
  if (auto status = validateMotionLimits(c.motion); !status) motion.fail("max_joint_speed_rad_s", status.error());
  if (auto status = top.finish(); !status) return Error{status.error()};
  return c;
}

ProbeJob::ProbeJob(const ProbeJobConfig& config, const ProbeSpec& probe, const ArmModel& arm,
                   const JointLimits& preferred, const SensingUnitFrames& frames, MotionPlanner& planner,
                   LeafSegmentationProvider& segmenter, ChamberHardware& hardware, ResultsLog& log, ProbeJobHooks hooks)
    : config_(config),
      probe_(probe),
      arm_(arm),
      frames_(frames),
      planner_(planner),
      segmenter_(segmenter),
      hardware_(hardware),
      log_(log),
      hooks_(std::move(hooks)),
      validator_(arm),
      pose_search_(kinematics_, arm.limits(), [&] {
        ProbePoseSearchConfig c = config.pose_search;
        c.tip_in_flange_m = frames.tip_in_flange_m;
        c.preferred = preferred;
        c.motion = config.motion;
        return c;
      }()) {
  rebuildObstacles({});
}

void ProbeJob::say(const std::string& text) const {
  if (hooks_.progress) hooks_.progress(text);
}

void ProbeJob::warn(const std::string& text) {
  say("warning: " + text);
  warnings_.push_back(text);
}

void ProbeJob::report(JobStageEvent::Stage stage, int plant, int plants, int target, int targets) {
  if (!hooks_.stage) return;
  JobStageEvent e;
  e.stage = stage;
  e.plant = plant;
  e.plants = plants;
  e.target = target;
  e.targets = targets;
  e.attempted = attempted_;
  e.probed = segments_probed_;
  e.segments_done = segments_done_;
  e.segments_total = segments_total_;
  hooks_.stage(e);
}

void ProbeJob::detail(const std::string& text) const {
  if (hooks_.detail) {
    hooks_.detail(text);
  } else {
    say(text);
  }
}

void ProbeJob::rebuildObstacles(const std::vector<Eigen::Vector3d>& points) {
  obstacles_ = points;
  obstacle_index_ = std::make_unique<ObstaclePoints>(obstacles_);
  // Only the cells that differ change (a new view adds cells, the fused scans free some and add others), so the
  // planner keeps its checked segments elsewhere. A failure (the planner node cannot be reached) makes the planner
  // refuse every plan until the next rebuild.
  if (auto set = planner_.setObstaclePoints(obstacles_); !set) {
    warn("the planner's occupancy could not be set: " + set.error());
  }
}

bool ProbeJob::isValid(const JointVector& q) const {
  if (arm_.inSelfCollision(q)) return false;
  std::vector<Obb> boxes;
  arm_.boxesInBase(q, boxes);
  for (Obb& box : boxes) {
    // Points sample the surfaces; a box can graze a surface between samples, so the test keeps a clearance of
    // about the point spacing.
    box.half_extents_m.array() += config_.clearance_m;
    if (obstacle_index_->anyInside(box)) return false;
  }
  return true;
}

std::string ProbeJob::describeCollision(const JointVector& q) const {
  if (arm_.inSelfCollision(q)) {
    const std::string detail = arm_.describeSelfCollision(q);
    return detail.empty() ? "self-collision or collision with the chamber walls" : detail;
  }
  std::vector<Obb> boxes;
  arm_.boxesInBase(q, boxes);
  for (size_t b = 0; b < boxes.size(); ++b) {
    boxes[b].half_extents_m.array() += config_.clearance_m;  // as isValid tests
    for (const Eigen::Vector3d& p : obstacles_) {
      if (boxes[b].contains(p)) {
        return "the box on DH frame " + std::to_string(arm_.boxes()[b].frame) + " comes within " +
               fmt(config_.clearance_m * 1e3, 0) + " mm of the map point (" + fmt(p.x()) + ", " + fmt(p.y()) + ", " +
               fmt(p.z()) + ")";
      }
    }
  }
  return "no collision";
}

ProbeJob::Move ProbeJob::planMove(const JointVector& goal) {
  Move move;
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
  const auto tool_travel = [&](const PlanResult& p) {
    return p.ok() ? pointTravel(arm_, p.path, kFlangeFrame, frames_.tip_in_flange_m)
                  : std::numeric_limits<double>::infinity();
  };
  // The job's cost of a path: its motion time (rest to rest at each waypoint) plus the tool travel, weighted as the
  // tour and the pose choice weigh it.
  const auto cost = [&](const PlanResult& p) {
    return p.ok() ? pathTime(p.path, config_.motion) + config_.order_tip_weight_s_per_m * tool_travel(p)
                  : std::numeric_limits<double>::infinity();
  };
  const bool long_move = move.plan.ok() && tool_travel(move.plan) > config_.long_move_m;
  // A roadmap path with stops between two poses near the canopy (the conservative grid refuses the straight move)
  // is often slower than lifting the tool, crossing and lowering it.
  const bool many_stops = move.plan.ok() && !move.plan.direct && move.plan.path.size() > 3;
  if ((not_connected || long_move || many_stops) && (start - home_).cwiseAbs().maxCoeff() > 1e-9 &&
      (goal - home_).cwiseAbs().maxCoeff() > 1e-9) {
    // Two poses outside the roadmap's ranges (another IK branch) are often close to each other, while the roadmap
    // path between them swings the arm through its own region: try over the top, the tool lifted straight up at
    // both ends, each of the three legs planned (usually direct); it replaces the path when its cost is lower.
    constexpr double kLiftsM[] = {0.10, 0.20};
    constexpr double kMaxLiftJointStepRad = 0.5;  // larger: the lifted pose is on another branch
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
      over.message = "over the top";
      if (cost(over) < cost(move.plan)) {
        move.plan = over;
      } else if (move.plan.ok()) {
        move.plan.total_ms = over.total_ms;  // the time spent on the alternative counts
      }
    }
  }
  if (!move.plan.ok() && not_connected && (start - home_).cwiseAbs().maxCoeff() > 1e-9 &&
      (goal - home_).cwiseAbs().maxCoeff() > 1e-9) {
    // Poses outside the roadmap's sampling ranges (imaging views, sweeps) may not reach it directly; home is
    // collision-free and well connected, so go through it.
    PlanResult to_home = planner_.plan(start, home_);
    PlanResult from_home = planner_.plan(home_, goal);
    if (to_home.ok() && from_home.ok()) {
      PlanResult via = to_home;
      via.path.insert(via.path.end(), from_home.path.begin() + 1, from_home.path.end());
      via.connect_ms += from_home.connect_ms;
      via.search_ms += from_home.search_ms;
      via.smoothing_ms += from_home.smoothing_ms;
      via.total_ms += from_home.total_ms + move.plan.total_ms;
      via.direct = false;
      via.message = "via home";
      move.plan = via;
    }
  }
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

Status ProbeJob::execute(const std::vector<JointVector>& path, const std::string& what, PathKind kind) {
  if (hooks_.executing) hooks_.executing(path, what);
  robot_motion_s_ += pathTime(path, config_.motion);
  return hardware_.executePath(path, kind);
}

std::optional<JointVector> ProbeJob::nearestValidSolution(const std::vector<Isometry>& T_base_flange_candidates) {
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

Status ProbeJob::checkSweepLine(const JointVector& q_start, double length_m, const Eigen::Vector3d& direction,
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
    return Error{"the sweep start is within " + fmt(kSweepSelfClearanceM * 1e3, 0) + " mm of self-collision"};
  }
  const Isometry T_start = kinematics_.forward(q_start);
  const int samples = std::max(2, static_cast<int>(std::ceil(length_m / kSweepCheckStepM)));
  JointVector q_previous = q_start;
  for (int i = 1; i <= samples; ++i) {
    Isometry T = T_start;
    T.pretranslate(length_m * i / samples * direction);
    auto solutions = kinematics_.inverse(T, arm_.limits());
    if (!solutions) return Error{"sweep line leaves the workspace"};
    const JointVector q = *nearestSolution(*solutions, q_previous);
    if ((q - q_previous).cwiseAbs().maxCoeff() > kMaxSweepJointStepRad) {
      return Error{"sweep line passes a singularity " + fmt(length_m * i / samples, 2) + " m along"};
    }
    if (!isValid(q)) {
      if (geometric) *geometric = true;
      return Error{"sweep line collides " + fmt(length_m * i / samples, 2) + " m along: " + describeCollision(q)};
    }
    if (i == samples && near_self(q)) {
      if (geometric) *geometric = true;
      return Error{"the sweep ends within " + fmt(kSweepSelfClearanceM * 1e3, 0) + " mm of self-collision"};
    }
    if (path) path->push_back(q);
    q_previous = q;
  }
  return Status::Ok();
}

Status ProbeJob::mapChamber(ProbeJobSummary& summary, std::vector<Eigen::Vector3d>& map_points) {
  for (size_t v = 0; v < config_.views.size(); ++v) {
    const ImagingView& view = config_.views[v];
    // The roll about the optical axis is free: take the collision-free solution nearest to the current joints.
    std::vector<Isometry> flange_poses;
    for (int roll = 0; roll < kViewRotations; ++roll) {
      const Isometry T_base_camera = lookAt(view.eye_m, view.target_m, 2.0 * M_PI * roll / kViewRotations);
      flange_poses.push_back(T_base_camera * frames_.T_flange_kinect.inverse());
    }
    const std::optional<JointVector> q_view = nearestValidSolution(flange_poses);
    if (!q_view) return Error{"imaging view " + std::to_string(v + 1) + " is unreachable or in collision"};
    const Move move = planMove(*q_view);
    if (!move.ok()) return Error{"no path to imaging view " + std::to_string(v + 1) + ": " + move.error};
    if (auto status = execute(move.path, "move to imaging view " + std::to_string(v + 1)); !status) return status;
    auto view_update = hardware_.captureView();
    if (!view_update) return Error{"Kinect view " + std::to_string(v + 1) + ": " + view_update.error()};
    // What the arm has seen so far is an obstacle for the next move.
    rebuildObstacles(view_update->map_points);
    std::string joints;
    for (int j = 0; j < kNumJoints; ++j) joints += (j ? " " : "") + fmt((*q_view)[j], 2);
    say("mapping: view " + std::to_string(v + 1) + "/" + std::to_string(config_.views.size()) + " at q [" + joints +
        "], " + std::to_string(view_update->view_points) + " points (" + std::to_string(view_update->flying_pixels) +
        " flying pixels, " + std::to_string(view_update->self_filtered) +
        " on the robot or the chamber removed), map " + std::to_string(obstacles_.size()) + " points");
  }
  map_points = obstacles_;
  summary.map_points = map_points.size();
  // The results folder keeps the clouds the job used.
  const std::string map_file = (std::filesystem::path(log_.path()).parent_path() / "chamber_map.pcd").string();
  pcl::PointCloud<pcl::PointXYZ> map_cloud;
  for (const Eigen::Vector3d& p : map_points) map_cloud.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  if (map_cloud.empty()) return Error{"the chamber map is empty (is the Kinect seeing anything?)"};
  try {  // PCL throws when the file cannot be opened
    if (pcl::io::savePCDFileBinary(map_file, map_cloud) != 0) warn("could not write " + map_file);
  } catch (const std::exception& e) {
    warn("could not write " + map_file + " (" + e.what() + ")");
  }
  return Status::Ok();
}

double ProbeJob::canopyTopUnder(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double fallback) const {
  std::vector<double> z;
  for (const Eigen::Vector3d& p : obstacles_) {
    if (p.x() >= lo.x() && p.x() <= hi.x() && p.y() >= lo.y() && p.y() <= hi.y()) z.push_back(p.z());
  }
  if (z.empty()) return fallback;
  // As the plant boxes: a few stray points (flying pixels the filter missed) do not lift the scanner.
  const size_t k = static_cast<size_t>(std::clamp(config_.plants.box_quantile, 0.0, 1.0) * (z.size() - 1));
  std::nth_element(z.begin(), z.begin() + k, z.end());
  return z[k];
}

std::vector<ProbeJob::SweepPass> ProbeJob::sweepPasses(const PlantBox& box, int sweep_axis, double raise_m) const {
  // The scanner looks down; its line (x axis) runs across the sweep direction, one pass per line width.
  const int line_axis = 1 - sweep_axis;
  const double width = box.max_m[line_axis] - box.min_m[line_axis];
  const int passes = std::max(1, static_cast<int>(std::ceil(width / config_.scan_line_coverage_m)));
  std::vector<SweepPass> out;
  for (int pass = 0; pass < passes; ++pass) {
    SweepPass p;
    p.T_base_scanner.linear().col(0) = Eigen::Vector3d::Unit(line_axis);
    p.T_base_scanner.linear().col(2) = -Eigen::Vector3d::UnitZ();
    p.T_base_scanner.linear().col(1) = p.T_base_scanner.linear().col(2).cross(p.T_base_scanner.linear().col(0));
    Eigen::Vector3d origin;
    origin[sweep_axis] = box.min_m[sweep_axis] - config_.scan_margin_m;
    origin[line_axis] = box.min_m[line_axis] + width * (pass + 0.5) / passes;
    // The height follows what lies under this pass's line (the map, every plant's points): the canopy top of the
    // strip the line covers, not the mock-up's pot height or the box top of a plant whose other side is taller.
    Eigen::Vector2d lo, hi;
    lo[sweep_axis] = box.min_m[sweep_axis] - config_.scan_margin_m;
    hi[sweep_axis] = box.max_m[sweep_axis] + config_.scan_margin_m;
    lo[line_axis] = origin[line_axis] - 0.5 * config_.scan_line_coverage_m;
    hi[line_axis] = origin[line_axis] + 0.5 * config_.scan_line_coverage_m;
    p.canopy_top_m = canopyTopUnder(lo, hi, box.max_m.z());
    origin.z() = p.canopy_top_m + config_.scan_canopy_range_m + raise_m;
    p.T_base_scanner.translation() = origin;
    p.motion.direction_base = Eigen::Vector3d::Unit(sweep_axis);
    p.motion.length_m = (box.max_m[sweep_axis] - box.min_m[sweep_axis]) + 2.0 * config_.scan_margin_m;
    p.motion.speed_mps = config_.scan_speed_mps;
    p.motion.accel_mps2 = p.motion.decel_mps2 = config_.scan_accel_mps2;
    out.push_back(p);
  }
  return out;
}

std::vector<JointVector> ProbeJob::sweepStarts(const SweepPass& pass) const {
  // The line may run either way: the scanner turned half a turn about its own optical axis.
  std::vector<JointVector> starts;
  const Isometry T_scanner_flange = frames_.T_flange_profilometer.inverse();
  for (int r = 0; r < kScanRotations; ++r) {
    const Isometry T = pass.T_base_scanner *
                       Eigen::AngleAxisd(2.0 * M_PI * r / kScanRotations, Eigen::Vector3d::UnitZ()) * T_scanner_flange;
    auto solutions = kinematics_.inverse(T, arm_.limits());
    if (solutions) starts.insert(starts.end(), solutions->begin(), solutions->end());
  }
  const JointVector q_now = hardware_.joints();
  std::sort(starts.begin(), starts.end(), [&](const JointVector& a, const JointVector& b) {
    return (a - q_now).cwiseAbs().sum() < (b - q_now).cwiseAbs().sum();
  });
  return starts;
}

Result<JointVector> ProbeJob::moveToSweepStart(const SweepPass& pass) {
  // Any IK branch of the start will do as long as the whole straight sweep from it is collision-free and the
  // planner reaches it: try them nearest to the current joints first. A collision is the same for every 2 pi
  // variant of a configuration (up to 64 per analytic solution), so it is tested once per geometric posture.
  const std::vector<JointVector> starts = sweepStarts(pass);
  const auto wrapped = [](const JointVector& q) {
    JointVector w = q;
    for (int j = 0; j < kNumJoints; ++j) w[j] = std::remainder(q[j], 2.0 * M_PI);
    return w;
  };
  std::vector<JointVector> colliding;  // wrapped postures whose start or sweep collides
  const auto known_colliding = [&](const JointVector& w) {
    for (const JointVector& c : colliding) {
      JointVector d = w - c;
      for (int j = 0; j < kNumJoints; ++j) d[j] = std::remainder(d[j], 2.0 * M_PI);
      if (d.cwiseAbs().maxCoeff() < 1e-6) return true;
    }
    return false;
  };
  std::string error = "no IK solution";
  int planned = 0;
  bool lifted = false;
  for (const JointVector& candidate : starts) {
    if (planned >= kMaxStartsToPlan) break;
    const JointVector w = wrapped(candidate);
    if (known_colliding(w)) continue;
    if (!isValid(candidate)) {
      error = "start pose collides: " + describeCollision(candidate);
      colliding.push_back(w);
      continue;
    }
    bool geometric = false;
    if (auto checked = checkSweepLine(candidate, pass.motion.length_m, pass.motion.direction_base, &geometric);
        !checked) {
      error = checked.error();
      if (geometric) colliding.push_back(w);
      continue;
    }
    ++planned;
    Move move = planMove(candidate);
    if (!planner_error_.empty()) return Error{"no path to the sweep start: " + move.error};
    const bool start_stuck = move.plan.status == PlanStatus::kStartNotConnected ||
                             move.plan.status == PlanStatus::kStartInCollision;  // the planner's coarser grid
    if (!move.ok() && start_stuck && !lifted && liftTool()) {
      lifted = true;  // once per pass: the arm ended the last sweep close to the canopy
      move = planMove(candidate);
      if (!planner_error_.empty()) return Error{"no path to the sweep start: " + move.error};
    }
    if (!move.ok()) {
      error = "no path to the sweep start: " + move.error;
      continue;
    }
    if (auto status = execute(move.path, "move to a sweep start"); !status) return Error{status.error()};
    return candidate;
  }
  const Eigen::Vector3d o = pass.T_base_scanner.translation();
  return Error{"no collision-free sweep with the scanner at (" + fmt(o.x()) + ", " + fmt(o.y()) + ", " + fmt(o.z()) +
               ") over " + std::to_string(starts.size()) + " IK solutions; last: " + error};
}

bool ProbeJob::liftTool() {
  const JointVector q = hardware_.joints();
  for (double h : {0.10, 0.20, 0.05}) {
    std::vector<JointVector> path;
    if (auto line = checkSweepLine(q, h, Eigen::Vector3d::UnitZ(), nullptr, &path); !line) {
      say("scan: lifting the tool " + fmt(h, 2) + " m is not possible: " + line.error());
      continue;
    }
    say("scan: the planner does not connect the arm's pose to its roadmap; lifting the tool " + fmt(h, 2) + " m");
    if (auto status = execute(path, "lift the tool " + fmt(h, 2) + " m", PathKind::kDense); !status) return false;
    return true;
  }
  return false;
}

Result<ProbeJob::SweepPass> ProbeJob::reachPass(const PlantBox& box, int sweep_axis, size_t index,
                                                double first_raise_m) {
  const double max_raise = config_.scan_max_canopy_range_m - config_.scan_canopy_range_m + 1e-9;
  std::string first_error;
  for (double raise = first_raise_m; raise <= max_raise; raise += config_.scan_raise_step_m) {
    SweepPass pass = sweepPasses(box, sweep_axis, raise)[index];
    auto q_start = moveToSweepStart(pass);
    if (!q_start) {
      if (!planner_error_.empty()) return Error{q_start.error()};
      if (first_error.empty()) first_error = q_start.error();
      continue;
    }
    if (raise > first_raise_m) {
      say("scan: plant " + std::to_string(box.id) + " pass " + std::to_string(index + 1) + " along " +
          (sweep_axis == 0 ? "x" : "y") + ": scanner raised by " + fmt(raise - first_raise_m, 2) + " m to " +
          fmt(pass.T_base_scanner.translation().z(), 3) + " (" + fmt(config_.scan_canopy_range_m + raise, 2) +
          " m above the canopy top) because " + first_error);
    }
    pass.motion.T_base_flange_start = kinematics_.forward(*q_start);
    pass.motion.q_start = *q_start;
    return pass;
  }
  const SweepPass lowest = sweepPasses(box, sweep_axis, first_raise_m)[index];
  return Error{"along " + std::string(sweep_axis == 0 ? "x" : "y") + " with the scanner " +
               fmt(config_.scan_canopy_range_m + first_raise_m, 2) + ".." + fmt(config_.scan_max_canopy_range_m, 2) +
               " m above the canopy top at z " + fmt(lowest.canopy_top_m, 3) + " (job.scanning.canopy_range_m.." +
               "max_canopy_range_m; the profilometer sees 0.155..0.445 m): " + first_error};
}

Status ProbeJob::scanPlant(PlantResult& plant, pcl::PointCloud<pcl::PointXYZ>& scan) {
  const PlantBox& box = plant.box;
  CropBox crop;
  crop.min_m = box.min_m - Eigen::Vector3d::Constant(config_.scan_margin_m);
  crop.max_m = box.max_m + Eigen::Vector3d::Constant(config_.scan_margin_m);
  crop.min_m.z() = box.min_m.z() - 1.0;  // everything the scanner sees below the canopy top belongs to the plant
  // Unobserved space is confined to the plant and the sweeps' margins, from the plant's lowest map point up.
  plant.coverage.region.min_m = crop.min_m;
  plant.coverage.region.min_m.z() = box.min_m.z();
  plant.coverage.region.max_m = crop.max_m;
  plant.coverage.region.max_m.z() = box.max_m.z();
  // A line observes the band the passes are spaced for, and the crop's margin beside it.
  const double half_width_m = 0.5 * config_.scan_line_coverage_m + config_.scan_margin_m;
  // A placed line stands for the sheet half-way to its neighbours (<= 0.5 mm apart at the sparsest accepted spacing).
  constexpr double kLineSheetPadM = 0.001;
  const double pad_m = kLineSheetPadM;
  // Sweep along base x (the paper's choice) or, if the arm reaches no pass along x, along base y; each pass is raised
  // while its sweep is blocked, and a pass that cannot be swept at all is skipped with a warning (its strip stays
  // unobserved) as long as another pass of the plant is swept.
  std::string errors;
  size_t done = 0, passes = 0;
  auto sweepAlong = [&](const SweepPass& pass) -> Result<SweepScan> {
    auto swept = hardware_.sweep(pass.motion, crop);
    if (!swept) return Error{"profilometer: " + swept.error()};
    robot_motion_s_ += trapezoidTime(pass.motion.length_m, pass.motion.speed_mps, pass.motion.accel_mps2);
    return swept;
  };
  for (int axis : {0, 1}) {
    const std::vector<SweepPass> planned = sweepPasses(box, axis);
    passes = planned.size();
    std::vector<std::string> skipped;
    for (size_t i = 0; i < passes; ++i) {
      SweepStrip strip;
      strip.start_m = planned[i].T_base_scanner.translation();
      strip.direction = planned[i].motion.direction_base;
      strip.across = planned[i].T_base_scanner.linear().col(0);
      strip.length_m = planned[i].motion.length_m;
      strip.half_width_m = half_width_m;
      auto pass = reachPass(box, axis, i, 0.0);
      if (!pass) {
        if (!planner_error_.empty()) return Error{pass.error()};  // no other pass or axis helps
        skipped.push_back("pass " + std::to_string(i + 1) + "/" + std::to_string(passes) + " " + pass.error());
        plant.coverage.strips.push_back(strip);
        continue;
      }
      auto swept = sweepAlong(*pass);
      if (!swept) return Error{swept.error()};
      ++done;
      const std::string where = "scan: plant " + std::to_string(box.id) + " pass " + std::to_string(i + 1);
      strip.addCovered(swept->covered, pad_m);
      // A stretch no line covered leaves part of the plant unobserved; the sweep is taken again and every sweep's
      // lines are kept (a burst lost in one sweep is rarely lost at the same place in the next).
      auto short_of_lines = [&] {
        return strip.uncoveredLength(config_.coverage.min_gap_m) > config_.scan_max_missing_fraction * strip.length_m;
      };
      std::vector<SweepScan> sweeps{std::move(*swept)};
      auto lost = [&] {
        return fmt(strip.uncoveredLength(config_.coverage.min_gap_m) * 1e3, 0) + " mm of " +
               fmt(strip.length_m * 1e3, 0) + " mm unobserved (" + std::to_string(sweeps.back().missing_lines) +
               " lines missing in the last sweep)";
      };
      for (int retry = 1; retry <= config_.scan_sweep_retries && short_of_lines(); ++retry) {
        say(where + ": " + lost() + "; sweeping it again (" + std::to_string(retry) + " of " +
            std::to_string(config_.scan_sweep_retries) + ")");
        auto again_pass = reachPass(box, axis, i, 0.0);
        if (!again_pass) {
          if (!planner_error_.empty()) return Error{again_pass.error()};
          say(where + ": warning: cannot return to the start of the pass: " + again_pass.error());
          break;
        }
        auto again = sweepAlong(*again_pass);
        if (!again) return Error{again.error()};
        strip.addCovered(again->covered, pad_m);
        sweeps.push_back(std::move(*again));
        if (!short_of_lines()) say(where + ": complete on sweep " + std::to_string(sweeps.size()));
      }
      if (short_of_lines()) {
        warn(where + ": still " + lost() + " after " + std::to_string(sweeps.size()) +
             " sweep(s); that space is kept as an obstacle");
      }
      for (const SweepScan& s : sweeps) {
        for (const auto& w : s.warnings) say(where + ": warning: " + w);
        plant.scan_lines += s.lines;
        for (const Eigen::Vector3f& p : s.points) scan.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      }
      plant.coverage.strips.push_back(std::move(strip));
    }
    if (done > 0) {
      for (const std::string& s : skipped) warn("scan: plant " + std::to_string(box.id) + ": skipped " + s);
      break;
    }
    for (const std::string& s : skipped) errors += (errors.empty() ? "" : "; ") + s;
    say("scan: plant " + std::to_string(box.id) + ": no pass along " + (axis == 0 ? "x" : "y") + " can be swept" +
        (axis == 0 ? "; trying y" : ""));
  }
  if (done == 0) return Error{"no collision-free sweep: " + errors};
  for (const SweepStrip& strip : plant.coverage.strips) {
    plant.unobserved_m += strip.uncoveredLength(config_.coverage.min_gap_m);
  }
  if (scan.empty()) {
    return Error{"no pass saw the plant (" + std::to_string(done) + " of " + std::to_string(passes) + " swept)"};
  }
  auto regular = voxelGridSafe(scan, config_.scan_voxel_size_m);
  if (!regular) return Error{"voxel grid: " + regular.error()};
  scan = **regular;
  plant.scan_points = scan.size();
  return Status::Ok();
}

ProbeAttempt ProbeJob::attemptCandidate(const PlantResult& plant, const LeafSegmentInfo& segment, size_t index,
                                        const ProbeTarget& candidate, bool preferred_only, const JointVector* hint) {
  last_motion_ = {};
  ProbeAttempt attempt;
  attempt.plant_id = plant.box.id;
  attempt.segment_id = static_cast<int>(segment.id);
  attempt.candidate_id = static_cast<int>(index);
  if (auto leaf = plant.leaf_ids.find(segment.id); leaf != plant.leaf_ids.end()) attempt.leaf_id = leaf->second;
  attempt.target_m = candidate.position;
  attempt.normal = candidate.normal;
  auto poses = pose_search_.findRanked(
      candidate.position, candidate.normal, probe_, hint ? *hint : hardware_.joints(),
      [this](const JointVector& q) { return isValid(q); }, config_.poses_per_candidate, nullptr, preferred_only);
  if (!poses) {
    attempt.outcome = ProbeOutcome::kUnreachable;
    attempt.reason = poses.error();
    return attempt;
  }
  // Of the ranked poses the planner reaches (each costs one query, ~ms), the one whose path is quickest and
  // shortest for the tool (estimated time + order_tip_weight_s_per_m x tool travel): a pose whose path swings
  // through home or another branch loses to one a little further down the ranking. A direct path ends the search.
  const ProbePose* pose = nullptr;
  Move move;
  PlanningStageTimes planning;
  double best_cost = std::numeric_limits<double>::infinity();
  for (const ProbePose& p : *poses) {
    Move m = planMove(p.q_approach);
    if (!planner_error_.empty()) {
      attempt.outcome = ProbeOutcome::kExecutionFailed;  // stops the job; the row is not logged (nothing was tried)
      attempt.reason = m.error;
      return attempt;
    }
    planning.connect_ms += m.plan.connect_ms;
    planning.search_ms += m.plan.search_ms;
    planning.smoothing_ms += m.plan.smoothing_ms;
    planning.total_ms += m.plan.total_ms;
    if (!m.ok()) {
      if (!pose) {
        pose = &p;
        move = std::move(m);
      }
      continue;
    }
    const double cost =
        pathTime(m.path, config_.motion) +
        config_.order_tip_weight_s_per_m * pointTravel(arm_, m.path, kFlangeFrame, frames_.tip_in_flange_m);
    const bool direct = m.plan.direct;
    if (cost < best_cost) {
      best_cost = cost;
      pose = &p;
      move = std::move(m);
    }
    if (direct) break;
  }
  attempt.joint_goal = pose->q_probe;
  const PlanResult& plan = move.plan;
  attempt.planning = planning;  // every query of this attempt
  if (!move.ok()) {
    attempt.outcome = ProbeOutcome::kNoPath;
    attempt.reason = move.error + " (" + std::to_string(poses->size()) + " probing poses tried)";
    return attempt;
  }
  std::vector<JointVector> path = move.path;
  path.insert(path.end(), pose->approach_path.begin() + 1, pose->approach_path.end());
  last_motion_ = {pose->q_approach, path};
  attempt.tool_travel_m = pointTravel(arm_, path, kFlangeFrame, frames_.tip_in_flange_m);
  attempt.elbow_travel_m = pointTravel(arm_, path, kElbowFrame, Eigen::Vector3d::Zero());
  attempt.motion_s = pathTime(move.path, config_.motion) + pathTime(pose->approach_path, config_.motion);
  if (attempt.tool_travel_m > config_.long_move_m) attempt.long_move = longMoveReason(move.path, plan);
  const std::string target = "plant " + std::to_string(attempt.plant_id) + " segment " +
                             std::to_string(attempt.segment_id) + " candidate " + std::to_string(attempt.candidate_id);
  Status status = execute(move.path, "move to the approach pose of " + target);
  if (status) status = execute(pose->approach_path, "final approach to " + target, PathKind::kDense);
  std::string instrument_error;
  if (status) {
    ReadingRequest request;
    request.probe = config_.probe;
    request.plant_id = attempt.plant_id;
    request.leaf_id = attempt.leaf_id;
    request.segment_id = attempt.segment_id;
    request.T_base_tip = kinematics_.forward(pose->q_probe) * Eigen::Translation3d(frames_.tip_in_flange_m);
    request.target_m = candidate.position;
    request.normal = candidate.normal;
    auto reading = hardware_.measure(probe_, request);
    if (reading) {
      attempt.reading = std::move(*reading);
    } else if (reading.code() == ErrorCode::kCancelled || reading.code() == ErrorCode::kRobotLost) {
      status = reading.failure();
    } else {
      instrument_error = reading.error();  // the arm still retreats and the job goes on
    }
  }
  const std::vector<JointVector> retreat(pose->approach_path.rbegin(), pose->approach_path.rend());
  if (status) status = execute(retreat, "retreat from " + target, PathKind::kDense);
  if (!status) {
    attempt.outcome = ProbeOutcome::kExecutionFailed;
    attempt.reason = status.error();
    return attempt;
  }
  if (!instrument_error.empty()) {
    attempt.outcome = ProbeOutcome::kInstrumentFailed;
    attempt.reason = "instrument: " + instrument_error;
    warn(target + ": the instrument failed (" + instrument_error + "); the arm retreated and the job goes on");
    if (hooks_.score) hooks_.score(attempt, pose->q_probe);
    return attempt;
  }
  attempt.outcome = ProbeOutcome::kProbed;
  attempt.reason = "probed; planned path of " + std::to_string(move.path.size()) + " waypoints" +
                   (plan.direct ? " (direct)" : "") + (plan.message == "via home" ? " (via home)" : "") +
                   (plan.message == "over the top" ? " (over the top)" : "") + "; move " +
                   fmt(pathTime(move.path, config_.motion), 2) + " s " +
                   fmt(pointTravel(arm_, move.path, kFlangeFrame, frames_.tip_in_flange_m), 3) + " m, approach " +
                   fmt(pathTime(pose->approach_path, config_.motion), 2) + " s " +
                   fmt(pointTravel(arm_, pose->approach_path, kFlangeFrame, frames_.tip_in_flange_m), 3) + " m";
  if (hooks_.score) hooks_.score(attempt, pose->q_probe);
  return attempt;
}

std::string ProbeJob::longMoveReason(const std::vector<JointVector>& path, const PlanResult& plan) const {
  std::vector<std::string> why;
  if (plan.message == "via home") why.push_back("via home (start or goal not connected to the roadmap)");
  if (plan.message == "over the top") why.push_back("over the top (start or goal not connected to the roadmap)");
  if (plan.message.find("retreat") != std::string::npos) why.push_back("via a retreat waypoint");
  const JointVector& a = path.front();
  const JointVector& b = path.back();
  // A joint that turns by more than a quarter turn between two probing poses changes the IK branch (shoulder,
  // elbow or wrist flip) or spins the wrist.
  constexpr double kBranchChangeRad = M_PI / 2.0;
  for (int j = 0; j < kNumJoints; ++j) {
    if (std::abs(b[j] - a[j]) > kBranchChangeRad) {
      why.push_back(std::string(j >= 3 ? "wrist " + std::to_string(j - 2) : "joint " + std::to_string(j + 1)) +
                    " turns " + fmt(b[j] - a[j], 2) + " rad");
    }
  }
  const Eigen::Vector3d tip_a = kinematics_.forward(a) * frames_.tip_in_flange_m;
  const Eigen::Vector3d tip_b = kinematics_.forward(b) * frames_.tip_in_flange_m;
  const double straight_m = (tip_b - tip_a).norm();
  const double travel_m = pointTravel(arm_, path, kFlangeFrame, frames_.tip_in_flange_m);
  if (!plan.direct && travel_m > 1.5 * straight_m + 0.2) {
    why.push_back("detour: " + std::to_string(path.size()) + " waypoints for a tip " + fmt(straight_m, 2) + " m away");
  }
  if (why.empty()) why.push_back("the target is " + fmt(straight_m, 2) + " m from the previous pose");
  std::string out;
  for (const std::string& w : why) out += (out.empty() ? "" : "; ") + w;
  return out;
}

std::vector<const ProbeTarget*> ProbeJob::segmentCandidates(const LeafSegmentation& seg, size_t segment_index) const {
  const size_t id = seg.segments[segment_index].id;
  std::vector<const ProbeTarget*> candidates;
  for (const ProbeTarget& c : seg.candidates) {
    if (c.segment == id) candidates.push_back(&c);
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const ProbeTarget* a, const ProbeTarget* b) { return a->rms_m < b->rms_m; });
  if (candidates.size() > static_cast<size_t>(config_.max_candidates_per_segment)) {
    candidates.resize(config_.max_candidates_per_segment);
  }
  return candidates;
}

std::vector<size_t> ProbeJob::choiceTour(const std::vector<std::pair<size_t, size_t>>& paper,
                                         const ProbeJobSummary& summary, bool preferred_only, const std::string& what,
                                         std::vector<size_t>* unplaced) {
  // Choices per target: distinct collision-checked probing poses (inside the roadmap ranges in pass 1; any IK branch
  // in pass 2) of its first candidates that have one (lowest RMS first). The tour picks the order and one choice
  // per target together (planClusteredVisitOrder: the cost of an order is that of its best choices); the attempt
  // tries the chosen pose first. No choice at all: visited last, and reported.
  const JointVector q_now = hardware_.joints();
  const Eigen::Vector3d tip_now = kinematics_.forward(q_now) * frames_.tip_in_flange_m;
  const auto valid = [this](const JointVector& x) { return isValid(x); };
  struct Choice {
    size_t candidate;
    JointVector q_probe, q_approach;
    Eigen::Vector3d tip;
  };
  std::vector<Choice> nodes;
  ClusteredVisitProblem problem;
  problem.first_node.push_back(0);
  for (size_t t = 0; t < paper.size(); ++t) {
    const LeafSegmentation& seg = summary.plants[paper[t].first].segmentation;
    order_hints_.erase(paper[t]);
    int with_pose = 0;
    for (const ProbeTarget* c : segmentCandidates(seg, paper[t].second)) {
      if (with_pose >= config_.order_candidates_per_target) break;
      auto poses = pose_search_.findRanked(c->position, c->normal, probe_, q_now, valid,
                                           static_cast<size_t>(config_.order_choices_per_target), nullptr,
                                           preferred_only, config_.order_choice_separation_rad);
      if (!poses) continue;
      ++with_pose;
      for (const ProbePose& p : *poses) {
        nodes.push_back({static_cast<size_t>(c - seg.candidates.data()), p.q_probe, p.q_approach,
                         kinematics_.forward(p.q_approach) * frames_.tip_in_flange_m});
      }
    }
    problem.first_node.push_back(nodes.size());
  }
  // Cost of a move: the joint motion time between the approach configurations (where a move starts and ends) plus
  // the tip's straight distance, weighted: far targets mean roadmap paths with stops and longer tool travel.
  const double w = config_.order_tip_weight_s_per_m;
  problem.between = Eigen::MatrixXd::Zero(nodes.size(), nodes.size());
  for (size_t a = 0; a < nodes.size(); ++a) {
    problem.from_start.push_back(moveTime(q_now, nodes[a].q_approach, config_.motion) +
                                 w * (nodes[a].tip - tip_now).norm());
    problem.to_end.push_back(moveTime(nodes[a].q_approach, home_, config_.motion));
    for (size_t b = 0; b < nodes.size(); ++b) {
      problem.between(a, b) =
          moveTime(nodes[a].q_approach, nodes[b].q_approach, config_.motion) + w * (nodes[a].tip - nodes[b].tip).norm();
    }
  }
  VisitOrderConfig order_config;
  order_config.time_limit_ms = config_.order_time_limit_ms;
  auto tour = planClusteredVisitOrder(problem, order_config);
  if (!tour) {
    say("order: " + what + ": " + tour.error() + "; keeping the paper's order");
    std::vector<size_t> identity(paper.size());
    for (size_t t = 0; t < paper.size(); ++t) identity[t] = t;
    return identity;
  }
  std::vector<size_t> placed;
  // A lower bound on the joint motion time of the probe moves over these choices, whatever the order: every placed
  // target is reached once, at best by its cheapest arrival (from the start or from another target's choice).
  double bound_s = 0.0;
  for (size_t t = 0; t < paper.size(); ++t) {
    if (problem.first_node[t + 1] == problem.first_node[t]) continue;
    placed.push_back(t);
    double arrival = std::numeric_limits<double>::infinity();
    for (size_t b = problem.first_node[t]; b < problem.first_node[t + 1]; ++b) {
      arrival = std::min(arrival, moveTime(q_now, nodes[b].q_approach, config_.motion));
      for (size_t a = 0; a < nodes.size(); ++a) {
        if (a < problem.first_node[t] || a >= problem.first_node[t + 1]) {
          arrival = std::min(arrival, moveTime(nodes[a].q_approach, nodes[b].q_approach, config_.motion));
        }
      }
    }
    bound_s += arrival;
  }
  double tour_motion_s = 0.0;  // the chosen tour's joint motion time alone (without the tip-distance term)
  for (size_t k = 0; k < tour->choice.size(); ++k) {
    tour_motion_s += moveTime(k == 0 ? q_now : nodes[tour->choice[k - 1]].q_approach, nodes[tour->choice[k]].q_approach,
                              config_.motion);
  }
  say("order: " + what + ": " + std::to_string(tour->order.size()) + " targets, " + std::to_string(nodes.size()) +
      " probing-pose choices, estimated motion " + fmt(tour->cost, 1) + " s (nearest neighbour " +
      fmt(tour->nearest_neighbour_cost, 1) + " s, paper order with the best choices " +
      fmt(clusteredTourCost(problem, placed), 1) + " s), " + std::to_string(tour->improvements) + " improvements in " +
      fmt(tour->elapsed_ms, 1) + " ms" + (tour->converged ? "" : " (time limit: best tour so far)") +
      "; its joint motion " + fmt(tour_motion_s, 1) + " s, any order over these choices >= " + fmt(bound_s, 1) + " s");
  std::vector<size_t> ordered;
  for (size_t k = 0; k < tour->order.size(); ++k) {
    ordered.push_back(tour->order[k]);
    order_hints_[paper[tour->order[k]]] = {nodes[tour->choice[k]].candidate, nodes[tour->choice[k]].q_probe};
  }
  for (size_t t : tour->skipped) ordered.push_back(t);  // still attempted (and recorded)
  if (unplaced) *unplaced = tour->skipped;
  std::string names;
  for (size_t t : tour->skipped) {
    const PlantResult& plant = summary.plants[paper[t].first];
    names += " " + std::to_string(plant.box.id) + "/" + std::to_string(plant.segmentation.segments[paper[t].second].id);
  }
  if (!names.empty()) {
    say("order: " + what + ": no collision-free probing pose" + (preferred_only ? " inside the roadmap ranges" : "") +
        ", visited last (plant/segment):" + names);
  }
  return ordered;
}

std::vector<std::pair<size_t, size_t>> ProbeJob::visitOrder(ProbeJobSummary& summary) {
  const auto started = Clock::now();
  summary.order = config_.order;
  std::vector<std::pair<size_t, size_t>> paper;
  for (size_t p = 0; p < summary.plants.size(); ++p) {
    for (size_t s = 0; s < summary.plants[p].segmentation.segments.size(); ++s) paper.emplace_back(p, s);
  }
  if (config_.order == VisitOrderKind::kPaper || paper.size() < 2) return paper;
  order_hints_.clear();
  std::vector<size_t> unplaced;
  std::vector<std::pair<size_t, size_t>> ordered;
  for (size_t t : choiceTour(paper, summary, true, "shortest", &unplaced)) ordered.push_back(paper[t]);
  summary.order_unplaced = unplaced.size();
  summary.order_ms = secondsSince(started) * 1e3;
  return ordered;
}

Status ProbeJob::probeSegments(ProbeJobSummary& summary) {
  const auto started = Clock::now();
  size_t attempt_number = 0;
  struct SegmentWork {
    size_t plant = 0, segment = 0;
    std::vector<const ProbeTarget*> candidates;
    int probed = 0;
    bool second_pass = false;
    bool reported = false;               ///< its line of the terminal stream was printed
    std::vector<ProbeAttempt> deferred;  ///< pass-1 failures, recorded by pass 2 or as skipped
  };
  std::vector<SegmentWork> work;
  // One line per segment once it is done (the rows of each candidate go to the detail log).
  auto segmentDone = [&](SegmentWork& w) {
    if (w.reported) return;
    w.reported = true;
    ++segments_done_;
    if (w.probed > 0) ++segments_probed_;
    const PlantResult& plant = summary.plants[w.plant];
    const int segment_id = static_cast<int>(plant.segmentation.segments[w.segment].id);
    std::vector<ProbeAttempt> rows;
    for (const ProbeAttempt& r : log_.attempts()) {
      if (r.plant_id == plant.box.id && r.segment_id == segment_id) rows.push_back(r);
    }
    say("probing: " + formatSegmentProgress(segments_done_, work.size(), plant.box.id, segment_id, rows,
                                            w.candidates.size(), w.probed > 0, secondsSince(started)));
  };
  // Pass 1 tries only probing poses inside the roadmap's ranges (short moves) and records successes; pass 2,
  // needed only when pass 1 probed too little, allows any IK branch and records every attempt. Each candidate
  // gets one row: pass-1 failures that pass 2 does not retry are recorded as skipped, with their reason.
  auto runPass = [&](SegmentWork& w, bool preferred_only) -> Status {
    const PlantResult& plant = summary.plants[w.plant];
    const LeafSegmentInfo& segment = plant.segmentation.segments[w.segment];
    const LeafSegmentation& seg = plant.segmentation;
    report(JobStageEvent::Stage::kProbing, static_cast<int>(w.plant + 1), static_cast<int>(summary.plants.size()),
           static_cast<int>(w.segment + 1), static_cast<int>(seg.segments.size()));
    w.second_pass = w.second_pass || !preferred_only;
    const auto keyOf = [&](const ProbeTarget* candidate) {
      ProbeAttempt key;
      key.plant_id = plant.box.id;
      key.segment_id = static_cast<int>(segment.id);
      key.candidate_id = static_cast<int>(candidate - seg.candidates.data());
      return key;
    };
    if (preferred_only) {
      // On resume, what an earlier run probed counts before anything is tried (the tour may put another
      // candidate first this time); only pass 1 counts it, once.
      for (const ProbeTarget* candidate : w.candidates) {
        const ProbeAttempt key = keyOf(candidate);
        if (!log_.done(key)) continue;
        for (const auto& previous : log_.attempts()) {
          if (previous.key() == key.key() && previous.outcome == ProbeOutcome::kProbed) ++w.probed;
        }
      }
    }
    for (const ProbeTarget* candidate : w.candidates) {
      if (w.probed >= config_.probes_per_segment) break;
      const size_t index = static_cast<size_t>(candidate - seg.candidates.data());
      if (log_.done(keyOf(candidate))) continue;  // recorded by pass 1 or by an earlier run
      // Pass 1 tries the tour's choice first (the candidate leads w.candidates), ranked near the chosen pose. Pass 2
      // ranks near where the arm is (other IK branches: a choice ranked near the tour's pose may sit a 2 pi wrist
      // turn or a base swing away from the arm when an earlier target of the tour was not probed).
      const auto hint = order_hints_.find({w.plant, w.segment});
      const bool hinted = preferred_only && hint != order_hints_.end() && hint->second.first == index;
      ProbeAttempt attempt =
          attemptCandidate(plant, segment, index, *candidate, preferred_only, hinted ? &hint->second.second : nullptr);
      if (!planner_error_.empty()) {
        return Error{"planner unavailable (" + planner_error_ + "); plant " + std::to_string(attempt.plant_id) +
                     " segment " + std::to_string(attempt.segment_id) +
                     " and the rest were not tried, --resume continues there"};
      }
      if (preferred_only && attempt.outcome != ProbeOutcome::kProbed &&
          attempt.outcome != ProbeOutcome::kExecutionFailed) {
        w.deferred.push_back(attempt);  // pass 2, if needed, tries it with every IK branch
        continue;
      }
      ++attempt_number;
      ++attempted_;
      if (attempt.outcome == ProbeOutcome::kProbed) ++w.probed;
      if (auto status = log_.append(attempt); !status) return status;
      if (hooks_.attempt_recorded) hooks_.attempt_recorded(attempt, last_motion_);
      detail("probe " + std::to_string(attempt_number) + ": plant " + std::to_string(attempt.plant_id) + " segment " +
             std::to_string(attempt.segment_id) + " candidate " + std::to_string(attempt.candidate_id) + ": " +
             toString(attempt.outcome) +
             (attempt.outcome == ProbeOutcome::kProbed
                  ? " (planning " + fmt(attempt.planning.total_ms) + " ms, tool " + fmt(attempt.tool_travel_m, 2) +
                        " m, " + fmt(attempt.motion_s, 2) + " s)"
                  : " - " + attempt.reason) +
             (attempt.long_move.empty() ? "" : "; long move: " + attempt.long_move));
      if (attempt.outcome == ProbeOutcome::kExecutionFailed) return Error{"execution failed: " + attempt.reason};
    }
    return Status::Ok();
  };
  auto finishSegment = [&](SegmentWork& w) -> Status {
    if (!w.second_pass) {
      for (ProbeAttempt& a : w.deferred) {
        a.reason = "not needed: the segment was probed from another candidate; inside the roadmap ranges: " + a.reason;
        a.outcome = ProbeOutcome::kSkipped;
        if (auto status = log_.append(a); !status) return status;
        if (hooks_.attempt_recorded) hooks_.attempt_recorded(a, {});
        detail("skipped: plant " + std::to_string(a.plant_id) + " segment " + std::to_string(a.segment_id) +
               " candidate " + std::to_string(a.candidate_id) + ": " + a.reason);
      }
    }
    if (w.probed > 0) ++summary.segments_probed;
    return Status::Ok();
  };

  for (const auto& [plant_index, segment_index] : visitOrder(summary)) {
    SegmentWork w;
    w.plant = plant_index;
    w.segment = segment_index;
    w.candidates = segmentCandidates(summary.plants[plant_index].segmentation, segment_index);
    if (auto hint = order_hints_.find({plant_index, segment_index}); hint != order_hints_.end()) {
      const ProbeTarget* chosen = &summary.plants[plant_index].segmentation.candidates[hint->second.first];
      std::stable_partition(w.candidates.begin(), w.candidates.end(),
                            [&](const ProbeTarget* c) { return c == chosen; });
    }
    work.push_back(std::move(w));
    ++summary.segments;
  }
  segments_total_ = work.size();
  segments_done_ = 0;
  if (config_.order == VisitOrderKind::kPaper) {
    // Segment by segment, both passes.
    for (SegmentWork& w : work) {
      if (auto status = runPass(w, true); !status) return status;
      if (w.probed < config_.probes_per_segment) {
        if (auto status = runPass(w, false); !status) return status;
      }
      if (auto status = finishSegment(w); !status) return status;
      segmentDone(w);
    }
  } else {
    // Pass 1 along the tour; then the segments pass 1 could not probe, which need other IK branches, in a tour of
    // their own (one swing over to those branches instead of one per segment), from where the arm is then.
    for (SegmentWork& w : work) {
      if (auto status = runPass(w, true); !status) return status;
      if (w.probed >= config_.probes_per_segment || w.deferred.empty()) segmentDone(w);
    }
    std::vector<size_t> left;
    std::vector<std::pair<size_t, size_t>> targets;
    for (size_t i = 0; i < work.size(); ++i) {
      if (work[i].probed >= config_.probes_per_segment || work[i].deferred.empty()) continue;
      left.push_back(i);
      targets.emplace_back(work[i].plant, work[i].segment);
    }
    if (!left.empty()) {
      // Their choices on any IK branch, chosen with the order (as pass 1's), from where the arm is now.
      for (size_t k : choiceTour(targets, summary, false, "other IK branches", nullptr)) {
        SegmentWork& w = work[left[k]];
        if (auto hint = order_hints_.find({w.plant, w.segment}); hint != order_hints_.end()) {
          const ProbeTarget* chosen = &summary.plants[w.plant].segmentation.candidates[hint->second.first];
          std::stable_partition(w.candidates.begin(), w.candidates.end(),
                                [&](const ProbeTarget* c) { return c == chosen; });
        }
        if (auto status = runPass(w, false); !status) return status;
        segmentDone(w);
      }
    }
    for (SegmentWork& w : work) {
      if (auto status = finishSegment(w); !status) return status;
      segmentDone(w);
    }
  }
  summary.probing_s = secondsSince(started);
  return Status::Ok();
}

Result<std::vector<PlantBox>> ProbeJob::separatePlants(ProbeJobSummary& summary,
                                                       const std::vector<Eigen::Vector3d>& map_points) {
  const auto t = Clock::now();
  std::vector<Eigen::Vector3f> map_f;
  map_f.reserve(map_points.size());
  for (const auto& p : map_points) map_f.push_back(p.cast<float>());
  auto boxes = clusterPlants(map_f, config_.num_plants, config_.plants);
  if (!boxes) return Error{boxes.error()};
  // k-means returns as many plants as asked for. More groups separated by clear gaps than plants means a wrong
  // --plants or something else inside the crop box (a wall strip, a stray object); fewer proves nothing (pots and
  // leaves of neighbouring plants touch), so only more is reported.
  if (const int seen = countSeparatePlants(map_f, config_.plants); seen > config_.num_plants) {
    say("plants: WARNING: asked for " + std::to_string(config_.num_plants) + " plants, but the map shows " +
        std::to_string(seen) + " groups of points " + fmt(config_.plants.separation_gap_m * 100.0, 0) +
        " cm or more apart from above; check --plants, or the crop box for a wall or stray object inside it");
  }
  summary.plant_separation_ms = secondsSince(t) * 1e3;
  if (hooks_.plants_found) hooks_.plants_found(*boxes);
  say("plants: " + std::to_string(boxes->size()) + " found in " + fmt(summary.plant_separation_ms, 1) + " ms");
  for (const PlantBox& b : *boxes) {
    say("plants: " + std::to_string(b.id) + ": box (" + fmt(b.min_m.x(), 2) + ", " + fmt(b.min_m.y(), 2) + ", " +
        fmt(b.min_m.z(), 2) + ") .. (" + fmt(b.max_m.x(), 2) + ", " + fmt(b.max_m.y(), 2) + ", " + fmt(b.max_m.z(), 2) +
        "), " + std::to_string(b.points) + " points");
  }
  return boxes;
}

Status ProbeJob::scanPlants(ProbeJobSummary& summary, const std::vector<PlantBox>& boxes,
                            std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans) {
  const auto t = Clock::now();
  scans.assign(boxes.size(), {});
  for (size_t i = 0; i < boxes.size(); ++i) {
    PlantResult plant;
    plant.box = boxes[i];
    report(JobStageEvent::Stage::kScanning, static_cast<int>(i + 1), static_cast<int>(boxes.size()));
    if (auto status = scanPlant(plant, scans[i]); !status) {
      return Error{"plant " + std::to_string(plant.box.id) + ": " + status.error()};
    }
    say("scan: plant " + std::to_string(i + 1) + "/" + std::to_string(boxes.size()) + ": " +
        std::to_string(plant.scan_lines) + " lines, " + std::to_string(plant.scan_points) + " points");
    summary.plants.push_back(std::move(plant));
  }
  summary.scanning_s = secondsSince(t);
  return Status::Ok();
}

void ProbeJob::fuseScans(ProbeJobSummary& summary, const std::vector<Eigen::Vector3d>& map_points,
                         const std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans) {
  // The scans replace the Kinect points they observed and explain; what the profilometer did not see stays (stems
  // under the canopy, undersides, laser shadows, lost lines), and space no line observed is blocked.
  std::vector<std::vector<Eigen::Vector3f>> scan_points(scans.size());
  std::vector<PlantCoverage> coverage;
  for (size_t i = 0; i < scans.size(); ++i) {
    for (const auto& p : scans[i]) scan_points[i].emplace_back(p.x, p.y, p.z);
  }
  for (const PlantResult& plant : summary.plants) coverage.push_back(plant.coverage);
  std::vector<Eigen::Vector3d> fused = fuseScansIntoMap(map_points, scan_points, coverage, config_.fusion_radius_m);
  for (PlantResult& plant : summary.plants) {
    const std::vector<Eigen::Vector3d> blocked = plant.coverage.unobservedPoints(map_points, config_.coverage);
    plant.unobserved_points = blocked.size();
    if (!blocked.empty()) {
      warn("scan: plant " + std::to_string(plant.box.id) + ": " + fmt(plant.unobserved_m * 1e3, 0) +
           " mm of its passes were not observed; " + std::to_string(blocked.size()) +
           " obstacle points keep the arm out of that space (leaves there are not probed)");
    }
    fused.insert(fused.end(), blocked.begin(), blocked.end());
  }
  rebuildObstacles(fused);
  summary.fused_points = fused.size();
}

void ProbeJob::segmentLeaves(ProbeJobSummary& summary, const std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans) {
  for (size_t i = 0; i < summary.plants.size(); ++i) {
    auto segmentation = segmenter_.segment(scans[i], static_cast<uint32_t>(summary.plants[i].box.id));
    if (!segmentation) {
      say("leaves: plant " + std::to_string(i) + ": " + segmentation.error());
      summary.leaf_segmentation_ms.push_back(0.0);
      continue;
    }
    summary.plants[i].segmentation = std::move(*segmentation);
    const LeafSegmentation& s = summary.plants[i].segmentation;
    summary.leaf_segmentation_ms.push_back(s.timings.total_ms);
    if (hooks_.plant_segmented) hooks_.plant_segmented(summary.plants[i]);
    say("leaves: plant " + std::to_string(i) + ": " + std::to_string(s.segments.size()) + " segments, " +
        std::to_string(s.candidates.size()) + " candidates in " + fmt(s.timings.total_ms, 1) + " ms" +
        (s.empty_reason.empty() ? "" : " (" + s.empty_reason + ")"));
  }
  std::vector<PlantSegmentation> exported;  // for the report's Figure 10
  for (const PlantResult& plant : summary.plants) exported.push_back({plant.box.id, &plant.segmentation});
  if (auto status = writeLeafSegmentations(std::filesystem::path(log_.path()).parent_path().string(), exported);
      !status) {
    warn(status.error());
  }
}

Status ProbeJob::returnHome() {
  const Move back = planMove(home_);
  if (!planner_error_.empty()) return Error{"the arm stays where it is: " + back.error};
  if (!back.ok()) {
    warn("no path back home: " + back.error);
    return Status::Ok();
  }
  return execute(back.path, "return home");
}

Result<SweepScan> ProbeJob::sweepFrom(const Isometry& T_base_scanner, SweepMotion motion, const CropBox& crop) {
  SweepPass pass;
  pass.T_base_scanner = T_base_scanner;
  pass.motion = motion;
  auto q_start = moveToSweepStart(pass);
  if (!q_start) return Error{q_start.error()};
  pass.motion.T_base_flange_start = kinematics_.forward(*q_start);
  pass.motion.q_start = *q_start;
  auto swept = hardware_.sweep(pass.motion, crop);
  if (!swept) return Error{"profilometer: " + swept.error()};
  robot_motion_s_ += trapezoidTime(pass.motion.length_m, pass.motion.speed_mps, pass.motion.accel_mps2);
  return swept;
}

ProbeAttempt ProbeJob::probeTarget(const ProbeTarget& target) {
  PlantResult plant;
  LeafSegmentInfo segment;
  segment.id = target.segment;
  ProbeAttempt attempt = attemptCandidate(plant, segment, 0, target, true);
  if (!planner_error_.empty()) return attempt;
  if (attempt.outcome == ProbeOutcome::kProbed || attempt.outcome == ProbeOutcome::kExecutionFailed) return attempt;
  return attemptCandidate(plant, segment, 0, target, false);
}

Result<ProbeJobSummary> ProbeJob::run() {
  ProbeJobSummary summary;
  home_ = hardware_.joints();

  // Stage 1: map the chamber from the Kinect views.
  report(JobStageEvent::Stage::kMapping);
  auto t = Clock::now();
  std::vector<Eigen::Vector3d> map_points;
  if (auto status = mapChamber(summary, map_points); !status) return Error{"mapping: " + status.error()};
  summary.mapping_s = secondsSince(t);
  // Stage 2: one box per plant.
  report(JobStageEvent::Stage::kSeparating);
  auto boxes = separatePlants(summary, map_points);
  if (!boxes) return Error{"plant separation: " + boxes.error()};
  // Stage 3: profilometer sweeps over each plant, fused with the map.
  std::vector<pcl::PointCloud<pcl::PointXYZ>> scans;
  report(JobStageEvent::Stage::kScanning, 0, static_cast<int>(boxes->size()));
  if (auto status = scanPlants(summary, *boxes, scans); !status) return Error{"scanning " + status.error()};
  fuseScans(summary, map_points, scans);
  // Stage 4: leaf segments and probing candidates per plant.
  report(JobStageEvent::Stage::kSegmenting, 0, static_cast<int>(boxes->size()));
  segmentLeaves(summary, scans);
  // Leaf identity (a study): stable leaf ids for today's segments, before any attempt is written.
  if (hooks_.identify) {
    if (auto status = hooks_.identify(summary.plants); !status) return Error{"leaf identity: " + status.error()};
  }
  // Stage 5: probe every segment that can be reached.
  if (auto status = probeSegments(summary); !status) return Error{"probing: " + status.error()};
  report(JobStageEvent::Stage::kFinishing);
  if (auto status = returnHome(); !status) return Error{"returning home: " + status.error()};
  summary.validator_rejections = validator_rejections_;
  summary.robot_motion_s = robot_motion_s_;
  summary.attempts = log_.attempts();
  summary.warnings = warnings_;
  return summary;
}

}  // namespace leaf_probe
