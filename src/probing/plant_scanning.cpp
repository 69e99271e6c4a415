#include "leaf_probe/probing/plant_scanning.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <sstream>

#include "leaf_probe/common/format.h"
#include "leaf_probe/common/stopwatch.h"
#include "leaf_probe/perception/scan_coverage.h"
#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/perception/voxel_neighbours.h"
#include "leaf_probe/planning/motion_time.h"

namespace leaf_probe {

namespace {

constexpr int kScanRotations = 2;    // the line may run either way along y
constexpr int kMaxStartsToPlan = 8;  // sweep starts (IK branches) tried with the planner before giving up

using Clock = std::chrono::steady_clock;

/// The extra view to sweep next: the untried candidate that sees the most unseen area per second (area at least
/// extra_view_min_area_m2, time within what is left of the budget); index -1 when none is left.
struct ExtraViewChoice {
  int index = -1;
  double area_m2 = 0.0;
  double time_s = 0.0;
};

ExtraViewChoice nextExtraView(const std::vector<CandidateSweep>& candidates, const std::vector<char>& tried,
                              const ViewGainModel& model, const Eigen::Vector3d& scanner_now, double left_s,
                              double sweep_speed_mps, const ProbeJobConfig& config) {
  // Approach moves are ranked at this tool speed (a rough figure: only the order of the candidates depends on it).
  constexpr double kApproachSpeedMps = 0.25;
  ExtraViewChoice best;
  double best_rate = 0.0;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (tried[i]) continue;
    const double area = model.predictedTargets(candidates[i]) * model.voxelArea();
    const double time_s = (candidates[i].T_base_scanner.translation() - scanner_now).norm() / kApproachSpeedMps +
                          trapezoidTime(candidates[i].length_m, sweep_speed_mps, config.scan_accel_mps2);
    if (area < config.extra_view_min_area_m2 || area <= 0.0 || time_s > left_s) continue;
    if (area / time_s > best_rate) {
      best.index = static_cast<int>(i);
      best_rate = area / time_s;
      best.area_m2 = area;
      best.time_s = time_s;
    }
  }
  return best;
}

/// A lowered or tilted sweep can end deep among the plants, where the planner's grid cuts the arm off from the
/// roadmap: every later move (the next plant, the whole probing stage) would then fail "start not connected".
/// The last sweep is retraced to its start, a pose the planner reached (the same straight line, checked again).
/// Fails only when the job must stop; otherwise a sweep that cannot be retraced is said and the job goes on.
Status retraceLastSweep(ArmMotion& motion, JobEvents& events, const CandidateSweep& last_swept,
                        const std::string& where) {
  std::vector<JointVector> back;
  const Status line = motion.checkStraightLine(motion.hardware().joints(), last_swept.length_m,
                                               -last_swept.direction.normalized(), nullptr, &back);
  if (line) {
    if (auto status = motion.execute(back, "retrace the last extra view", PathKind::kDense); !status) {
      if (motion.mustStop()) return status;
    }
  } else {
    events.say(where + ": the last sweep cannot be retraced (" + line.error() + "); the next move plans from its end");
  }
  return Status::Ok();
}

/// Pass `index` again, its scanner `lowering_m` lower: the line reaches that much deeper under the canopy.
CandidateSweep loweredSweep(const SweepPass& pass, double lowering_m, size_t index) {
  CandidateSweep c;
  c.T_base_scanner = pass.T_base_scanner;
  c.T_base_scanner.translation().z() -= lowering_m;
  c.direction = pass.motion.direction_base.normalized();
  c.length_m = pass.motion.length_m;
  c.kind = "lowered " + formatFixed(lowering_m, 2) + " m over pass " + std::to_string(index + 1);
  return c;
}

// Per top pass, the leaves to reach whose centre lies beyond its line's range, and how much lower the line must go.
struct DeepLeaves {
  std::vector<std::vector<int64_t>> ids;
  std::vector<double> lowering_m;
};

DeepLeaves deepLeavesPerPass(const std::vector<SweepPass>& passes, const std::vector<LeafToReach>& leaves,
                             int line_axis, double max_range_m) {
  // A leaf counts as out of reach when it lay this much above the far end of its pass's line: since it was scanned
  // it may have drooped or its pot moved, and the line's far end is its noisiest part.
  constexpr double kReachMarginM = 0.02;
  DeepLeaves deep;
  deep.ids.resize(passes.size());
  deep.lowering_m.assign(passes.size(), 0.0);
  for (const LeafToReach& leaf : leaves) {
    // The pass whose strip holds the leaf's centre (the nearest line, so a leaf between two strips has one).
    size_t nearest = 0;
    for (size_t i = 1; i < passes.size(); ++i) {
      if (std::abs(passes[i].T_base_scanner.translation()[line_axis] - leaf.centroid_m[line_axis]) <
          std::abs(passes[nearest].T_base_scanner.translation()[line_axis] - leaf.centroid_m[line_axis])) {
        nearest = i;
      }
    }
    const double reach_z = passes[nearest].T_base_scanner.translation().z() - max_range_m + kReachMarginM;
    if (leaf.centroid_m.z() < reach_z) {
      deep.ids[nearest].push_back(leaf.leaf_id);
      deep.lowering_m[nearest] = std::max(deep.lowering_m[nearest], reach_z - leaf.centroid_m.z());
    }
  }
  return deep;
}

}  // namespace

PlantScanner::PlantScanner(const ProbeJobConfig& config, const Isometry& T_flange_profilometer, ArmMotion& motion,
                           JobEvents& events)
    : config_(config),
      T_flange_profilometer_(T_flange_profilometer),
      motion_(motion),
      events_(events),
      sweep_speed_mps_(config.scan_speed_mps),
      observed_(config.coverage.lattice_m, config.coverage.shadow_depth_m) {}

double PlantScanner::canopyTopUnder(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double fallback) const {
  std::vector<double> z;
  for (const Eigen::Vector3d& p : motion_.obstacles()) {
    if (p.x() >= lo.x() && p.x() <= hi.x() && p.y() >= lo.y() && p.y() <= hi.y()) z.push_back(p.z());
  }
  if (z.empty()) return fallback;
  // As the plant boxes: a few stray points (flying pixels the filter missed) do not lift the scanner.
  const size_t k = static_cast<size_t>(std::clamp(config_.plants.box_quantile, 0.0, 1.0) * (z.size() - 1));
  std::nth_element(z.begin(), z.begin() + k, z.end());
  return z[k];
}

std::vector<SweepPass> PlantScanner::sweepPasses(const PlantBox& box, int sweep_axis, double raise_m) const {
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
    p.motion.speed_mps = sweep_speed_mps_;
    p.motion.accel_mps2 = p.motion.decel_mps2 = config_.scan_accel_mps2;
    out.push_back(p);
  }
  return out;
}
std::vector<JointVector> PlantScanner::sweepStarts(const SweepPass& pass) const {
  // The line may run either way: the scanner turned half a turn about its own optical axis.
  std::vector<JointVector> starts;
  const Isometry T_scanner_flange = T_flange_profilometer_.inverse();
  for (int r = 0; r < kScanRotations; ++r) {
    const Isometry T = pass.T_base_scanner *
                       Eigen::AngleAxisd(2.0 * M_PI * r / kScanRotations, Eigen::Vector3d::UnitZ()) * T_scanner_flange;
    auto solutions = motion_.kinematics().inverse(T, motion_.arm().limits());
    if (solutions) starts.insert(starts.end(), solutions->begin(), solutions->end());
  }
  const JointVector q_now = motion_.hardware().joints();
  std::sort(starts.begin(), starts.end(), [&](const JointVector& a, const JointVector& b) {
    return (a - q_now).cwiseAbs().sum() < (b - q_now).cwiseAbs().sum();
  });
  return starts;
}
Result<JointVector> PlantScanner::moveToSweepStart(const SweepPass& pass) {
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
  bool unstick_tried = false;
  for (const JointVector& candidate : starts) {
    if (planned >= kMaxStartsToPlan) break;
    const JointVector w = wrapped(candidate);
    if (known_colliding(w)) continue;
    if (!motion_.isValid(candidate)) {
      error = "start pose collides: " + motion_.describeCollision(candidate);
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
    PlannedMove move = motion_.planMove(candidate);
    if (motion_.plannerUnavailable()) return Error{"no path to the sweep start: " + move.error};
    if (!move.ok() && move.startCutOff() && !unstick_tried) {  // the planner's coarser grid
      unstick_tried = true;  // the arm's own pose, the same for every start: once per pass
      if (unstick()) {
        move = motion_.planMove(candidate);
        if (motion_.plannerUnavailable()) return Error{"no path to the sweep start: " + move.error};
      }
    }
    if (!move.ok()) {
      error = "no path to the sweep start: " + move.error;
      continue;
    }
    if (auto status = motion_.execute(move.path, "move to a sweep start"); !status) return status.failure();
    return candidate;
  }
  const Eigen::Vector3d o = pass.T_base_scanner.translation();
  return Error{"no collision-free sweep with the scanner at (" + formatFixed(o.x()) + ", " + formatFixed(o.y()) + ", " +
               formatFixed(o.z()) + ") over " + std::to_string(starts.size()) + " IK solutions; last: " + error};
}
bool PlantScanner::unstick() {
  // The arm ended the last sweep close to the canopy, where the planner's grid cuts it off from the roadmap: back the
  // way it came to the sweep's start, which the planner reached (the far end of a pass at the arm's reach cannot be
  // lifted: maize_twisted), or else lift the tool.
  return motion_.backToPlannedPose("scan") || motion_.liftTool();
}

Result<SweepPass> PlantScanner::reachPass(const PlantBox& box, int sweep_axis, size_t index, double first_raise_m) {
  const double max_raise = config_.scan_max_canopy_range_m - config_.scan_canopy_range_m + 1e-9;
  std::string first_error;
  for (double raise = first_raise_m; raise <= max_raise; raise += config_.scan_raise_step_m) {
    SweepPass pass = sweepPasses(box, sweep_axis, raise)[index];
    auto q_start = moveToSweepStart(pass);
    if (!q_start) {
      if (motion_.mustStop()) return q_start.failure();
      if (first_error.empty()) first_error = q_start.error();
      continue;
    }
    if (raise > first_raise_m) {
      events_.say("scan: plant " + std::to_string(box.id) + " pass " + std::to_string(index + 1) + " along " +
                  (sweep_axis == 0 ? "x" : "y") + ": scanner raised by " + formatFixed(raise - first_raise_m, 2) +
                  " m to " + formatFixed(pass.T_base_scanner.translation().z(), 3) + " (" +
                  formatFixed(config_.scan_canopy_range_m + raise, 2) + " m above the canopy top) because " +
                  first_error);
    }
    pass.motion.T_base_flange_start = motion_.kinematics().forward(*q_start);
    pass.motion.q_start = *q_start;
    return pass;
  }
  const SweepPass lowest = sweepPasses(box, sweep_axis, first_raise_m)[index];
  return Error{"along " + std::string(sweep_axis == 0 ? "x" : "y") + " with the scanner " +
               formatFixed(config_.scan_canopy_range_m + first_raise_m, 2) + ".." +
               formatFixed(config_.scan_max_canopy_range_m, 2) + " m above the canopy top at z " +
               formatFixed(lowest.canopy_top_m, 3) + " (job.scanning.canopy_range_m.." +
               "max_canopy_range_m; the profilometer sees 0.155..0.445 m): " + first_error};
}

Status PlantScanner::checkSweepLine(const JointVector& q_start, double length_m, const Eigen::Vector3d& direction,
                                    bool* geometric) const {
  return motion_.checkStraightLine(q_start, length_m, direction, geometric);
}

Result<SweepScan> PlantScanner::sweepAlong(const SweepPass& pass, const CropBox& crop) {
  // The sweep is a motion like any other: whoever watches executed paths (the simulation's audit against the true
  // scene) sees its line too, and it is part of the way back to the last planned pose.
  std::vector<JointVector> line;
  if (pass.motion.q_start && motion_.checkStraightLine(*pass.motion.q_start, pass.motion.length_m,
                                                       pass.motion.direction_base, nullptr, &line)) {
    if (events_.hooks().executing) events_.hooks().executing(line, "sweep");
  }
  // Everything the line saw is an obstacle, not only what lies in the plant's crop: a neighbour's leaf reaching over
  // the crop's side or above its top is seen by this plant's lines and cut from its scan, the Kinect can miss a thin
  // leaf tip there, and fusion drops the map points a line observed that a scan point explains. Without the points
  // beyond the crop, that space was free (dense_six_plants: an approach touched a neighbour's leaf tip the plant's
  // crop had cut). A line reaches at most half its far width (0.12 m) beside its pass, which lies inside the crop.
  constexpr double kLineReachBesideCropM = 0.15;
  CropBox seen = crop;
  seen.min_m.head<2>() -= Eigen::Vector2d::Constant(kLineReachBesideCropM);
  seen.max_m.head<2>() += Eigen::Vector2d::Constant(kLineReachBesideCropM);
  seen.max_m.z() += 1.0;
  auto swept = motion_.hardware().sweep(pass.motion, seen);
  if (!swept) return Error{"profilometer: " + swept.error(), swept.code()};
  motion_.noteDenseMotion(line);
  motion_.addMotionTime(trapezoidTime(pass.motion.length_m, pass.motion.speed_mps, pass.motion.accel_mps2));
  // Every point's ray, from the scanner where the line was taken: the line's plane is normal to the sweep direction,
  // so that is the start's origin moved along the sweep by the point's own offset along it.
  if (config_.coverage.shadow_depth_m > 0.0 && pass.motion.q_start) {
    const Eigen::Vector3d origin = (pass.motion.T_base_flange_start * T_flange_profilometer_).translation();
    const Eigen::Vector3d along = pass.motion.direction_base.normalized();
    for (const Eigen::Vector3f& p : swept->points) {
      const Eigen::Vector3d hit = p.cast<double>();
      observed_.addRay(origin + (hit - origin).dot(along) * along, hit);
    }
  }
  std::vector<Eigen::Vector3f>& beyond = beyond_crop_[scanning_box_id_];
  auto inside = std::stable_partition(swept->points.begin(), swept->points.end(),
                                      [&crop](const Eigen::Vector3f& p) { return crop.contains(p); });
  beyond.insert(beyond.end(), inside, swept->points.end());
  swept->points.erase(inside, swept->points.end());
  return swept;
}

Status PlantScanner::scanPlant(PlantResult& plant, pcl::PointCloud<pcl::PointXYZ>& scan) {
  const PlantBox& box = plant.box;
  scanning_box_id_ = box.id;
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
  // Sweep along base x (the paper's choice) or, if the arm reaches no pass along x, along base y; each pass is raised
  // while its sweep is blocked, and a pass that cannot be swept at all is skipped with a warning (its strip stays
  // unobserved) as long as another pass of the plant is swept.
  std::string errors;
  size_t done = 0, passes = 0;
  int swept_axis = 0;
  for (int axis : {0, 1}) {
    swept_axis = axis;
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
        if (motion_.mustStop()) return pass.failure();  // no other pass or axis helps
        skipped.push_back("pass " + std::to_string(i + 1) + "/" + std::to_string(passes) + " " + pass.error());
        plant.coverage.strips.push_back(strip);
        continue;
      }
      if (auto status = sweepWithRetries(box, axis, i, *pass, crop, strip, plant, scan); !status) return status;
      ++done;
      plant.coverage.strips.push_back(std::move(strip));
    }
    if (done > 0) {
      for (const std::string& s : skipped) events_.warn("scan: plant " + std::to_string(box.id) + ": skipped " + s);
      break;
    }
    for (const std::string& s : skipped) errors += (errors.empty() ? "" : "; ") + s;
    events_.say("scan: plant " + std::to_string(box.id) + ": no pass along " + (axis == 0 ? "x" : "y") +
                " can be swept" + (axis == 0 ? "; trying y" : ""));
  }
  if (done == 0) return Error{"no collision-free sweep: " + errors};
  for (const SweepStrip& strip : plant.coverage.strips) {
    plant.unobserved_m += strip.uncoveredLength(config_.coverage.min_gap_m);
  }
  if (scan.empty()) {
    return Error{"no pass saw the plant (" + std::to_string(done) + " of " + std::to_string(passes) + " swept)"};
  }
  if (config_.extra_views_budget_s > 0.0) {
    if (auto status = extraViews(plant, swept_axis, crop, scan); !status) return status;
  }
  if (const auto& to_reach = events_.hooks().leaves_to_reach) {
    // The study's answer only adds sweeps: without it the plant is scanned as on a first day, and the job says so.
    auto leaves = to_reach(box);
    if (!leaves) {
      events_.warn("scan: plant " + std::to_string(box.id) + ": no lowered sweeps for last time's leaves (" +
                   leaves.error() + ")");
    } else if (auto status = reachLeaves(plant, swept_axis, *leaves, crop, scan); !status) {
      return status;
    }
  }
  auto regular = voxelGridSafe(scan, config_.scan_voxel_size_m);
  if (!regular) return Error{"voxel grid: " + regular.error()};
  scan = **regular;
  plant.scan_points = scan.size();
  if (auto it = top_pass_scans_.find(box.id); it != top_pass_scans_.end()) {
    auto top = voxelGridSafe(it->second, config_.scan_voxel_size_m);
    if (top) it->second = **top;
  }
  return Status::Ok();
}

bool PlantScanner::tooSparse(const SweepScan& swept, double speed_mps, const std::string& where) {
  if (!(swept.line_period_s > 0.0)) return false;
  const double spacing_m = speed_mps * swept.line_period_s;
  constexpr double kTolerance = 1.02;  // a measured period scatters by a fraction of a percent
  if (spacing_m <= config_.scan_max_line_spacing_m * kTolerance) return false;
  const double slower_mps = config_.scan_max_line_spacing_m / swept.line_period_s;
  events_.say(where + ": lines came every " + formatFixed(swept.line_period_s * 1e3, 2) + " ms, " +
              formatFixed(spacing_m * 1e3, 2) + " mm apart at " + formatFixed(speed_mps, 3) +
              " m/s (job.scanning.max_line_spacing_m " + formatFixed(config_.scan_max_line_spacing_m * 1e3, 2) +
              " mm): sweeping at " + formatFixed(slower_mps, 3) + " m/s from now on, this pass again");
  sweep_speed_mps_ = std::min(sweep_speed_mps_, slower_mps);
  return true;
}

Status PlantScanner::sweepWithRetries(const PlantBox& box, int axis, size_t index, const SweepPass& pass,
                                      const CropBox& crop, SweepStrip& strip, PlantResult& plant,
                                      pcl::PointCloud<pcl::PointXYZ>& scan) {
  // A placed line stands for the sheet half-way to its neighbours (<= 0.5 mm apart at the sparsest accepted spacing).
  constexpr double kLineSheetPadM = 0.001;
  auto swept = sweepAlong(pass, crop);
  if (!swept) return swept.failure();
  const std::string where = "scan: plant " + std::to_string(box.id) + " pass " + std::to_string(index + 1);
  std::vector<SweepScan> sparse;
  if (tooSparse(*swept, pass.motion.speed_mps, where)) {
    // Swept again at the speed the measured line rate allows; the sparse sweep's lines are kept as well.
    auto slower_pass = reachPass(box, axis, index, 0.0);
    if (!slower_pass) {
      if (motion_.mustStop()) return slower_pass.failure();
      events_.warn(where + ": cannot return to the start of the pass to sweep it slower: " + slower_pass.error());
    } else {
      auto slower = sweepAlong(*slower_pass, crop);
      if (!slower) return slower.failure();
      sparse.push_back(std::move(*swept));
      swept = std::move(slower);
    }
  }
  strip.addCovered(swept->covered, kLineSheetPadM);
  // A stretch no line covered leaves part of the plant unobserved; the sweep is taken again and every sweep's
  // lines are kept (a burst lost in one sweep is rarely lost at the same place in the next).
  auto short_of_lines = [&] {
    return strip.uncoveredLength(config_.coverage.min_gap_m) > config_.scan_max_missing_fraction * strip.length_m;
  };
  std::vector<SweepScan> sweeps{std::move(*swept)};
  auto lost = [&] {
    return formatFixed(strip.uncoveredLength(config_.coverage.min_gap_m) * 1e3, 0) + " mm of " +
           formatFixed(strip.length_m * 1e3, 0) + " mm unobserved (" + std::to_string(sweeps.back().missing_lines) +
           " lines missing in the last sweep)";
  };
  for (int retry = 1; retry <= config_.scan_sweep_retries && short_of_lines(); ++retry) {
    events_.say(where + ": " + lost() + "; sweeping it again (" + std::to_string(retry) + " of " +
                std::to_string(config_.scan_sweep_retries) + ")");
    auto again_pass = reachPass(box, axis, index, 0.0);
    if (!again_pass) {
      if (motion_.mustStop()) return again_pass.failure();
      events_.say(where + ": warning: cannot return to the start of the pass: " + again_pass.error());
      break;
    }
    auto again = sweepAlong(*again_pass, crop);
    if (!again) return again.failure();
    strip.addCovered(again->covered, kLineSheetPadM);
    sweeps.push_back(std::move(*again));
    if (!short_of_lines()) events_.say(where + ": complete on sweep " + std::to_string(sweeps.size()));
  }
  if (short_of_lines()) {
    events_.warn(where + ": still " + lost() + " after " + std::to_string(sweeps.size()) +
                 " sweep(s); that space is kept as an obstacle");
  }
  for (SweepScan& s : sparse) sweeps.push_back(std::move(s));
  for (const SweepScan& s : sweeps) {
    for (const auto& w : s.warnings) events_.say(where + ": warning: " + w);
    plant.scan_lines += s.lines;
    for (const Eigen::Vector3f& p : s.points) scan.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  }
  return Status::Ok();
}

Status PlantScanner::scanPlants(ProbeJobSummary& summary, const std::vector<PlantBox>& boxes,
                                std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans) {
  const auto t = Clock::now();
  scans.assign(boxes.size(), {});
  for (size_t i = 0; i < boxes.size(); ++i) {
    PlantResult plant;
    plant.box = boxes[i];
    events_.report(JobStageEvent::Stage::kScanning, static_cast<int>(i + 1), static_cast<int>(boxes.size()), 0, 0,
                   plant.box.id);
    if (auto status = scanPlant(plant, scans[i]); !status) {
      return Error{"plant " + std::to_string(plant.box.id) + ": " + status.error(), status.code()};
    }
    events_.say("scan: plant " + std::to_string(i + 1) + "/" + std::to_string(boxes.size()) + ": " +
                std::to_string(plant.scan_lines) + " lines, " + std::to_string(plant.scan_points) + " points");
    summary.plants.push_back(std::move(plant));
  }
  summary.scanning_s = secondsSince(t);
  return Status::Ok();
}

void PlantScanner::fuse(ProbeJobSummary& summary, const std::vector<Eigen::Vector3d>& map_points,
                        const std::vector<pcl::PointCloud<pcl::PointXYZ>>& scans) {
  // The scans replace the Kinect points they observed and explain; what the profilometer did not see stays (stems
  // under the canopy, undersides, laser shadows, lost lines), and space no line observed is blocked.
  std::vector<std::vector<Eigen::Vector3f>> scan_points(scans.size());
  std::vector<PlantCoverage> coverage;
  for (size_t i = 0; i < scans.size(); ++i) {
    for (const auto& p : scans[i]) scan_points[i].emplace_back(p.x, p.y, p.z);
    if (i < summary.plants.size()) {
      if (auto it = beyond_crop_.find(summary.plants[i].box.id); it != beyond_crop_.end()) {
        scan_points[i].insert(scan_points[i].end(), it->second.begin(), it->second.end());
      }
    }
  }
  for (const PlantResult& plant : summary.plants) coverage.push_back(plant.coverage);
  std::vector<Eigen::Vector3d> fused = fuseScansIntoMap(map_points, scan_points, coverage, config_.fusion_radius_m);
  for (PlantResult& plant : summary.plants) {
    const std::vector<Eigen::Vector3d> blocked = plant.coverage.unobservedPoints(map_points, config_.coverage);
    plant.unobserved_points = blocked.size();
    if (!blocked.empty()) {
      events_.warn("scan: plant " + std::to_string(plant.box.id) + ": " + formatFixed(plant.unobserved_m * 1e3, 0) +
                   " mm of its passes were not observed; " + std::to_string(blocked.size()) +
                   " obstacle points keep the arm out of that space (leaves there are not probed)");
    }
    fused.insert(fused.end(), blocked.begin(), blocked.end());
    if (config_.coverage.shadow_depth_m > 0.0) {
      const std::vector<Eigen::Vector3d> unknown =
          observed_.unknownPoints(plant.coverage.region, kinect(), &plant.shadow_seen_by_kinect);
      plant.shadow_points = unknown.size();
      fused.insert(fused.end(), unknown.begin(), unknown.end());
    }
  }
  motion_.setObstacles(fused);
  summary.fused_points = fused.size();
}

std::vector<CandidateSweep> PlantScanner::extraViewCandidates(const PlantBox& box, int sweep_axis) const {
  // The pivot of a tilt: a line this far under the canopy top, along the pass, stays at its distance from the
  // scanner; the strip under the top leaves is seen from the side instead of from above.
  constexpr double kPivotBelowCanopyM = 0.10;
  std::vector<CandidateSweep> out;
  const std::vector<SweepPass> passes = sweepPasses(box, sweep_axis);
  for (size_t i = 0; i < passes.size(); ++i) {
    const SweepPass& pass = passes[i];
    const std::string over = " over pass " + std::to_string(i + 1);
    if (config_.extra_view_tilt_deg > 0.0) {
      const Eigen::Vector3d axis = pass.motion.direction_base.normalized();
      const double depth = pass.T_base_scanner.translation().z() - (pass.canopy_top_m - kPivotBelowCanopyM);
      const Eigen::Vector3d pivot = pass.T_base_scanner * Eigen::Vector3d(0.0, 0.0, depth);
      for (double sign : {-1.0, 1.0}) {
        const double angle = sign * config_.extra_view_tilt_deg * M_PI / 180.0;
        Isometry turn = Isometry::Identity();
        turn.translate(pivot);
        turn.rotate(Eigen::AngleAxisd(angle, axis));
        turn.translate(-pivot);
        CandidateSweep c;
        c.T_base_scanner = turn * pass.T_base_scanner;
        c.direction = axis;
        c.length_m = pass.motion.length_m;
        c.kind =
            "tilted " + std::string(sign > 0 ? "+" : "-") + formatFixed(config_.extra_view_tilt_deg, 0) + " deg" + over;
        out.push_back(c);
      }
    }
    if (config_.extra_view_lowering_m > 0.0) out.push_back(loweredSweep(pass, config_.extra_view_lowering_m, i));
  }
  return out;
}

Status PlantScanner::extraViews(PlantResult& plant, int sweep_axis, const CropBox& crop,
                                pcl::PointCloud<pcl::PointXYZ>& scan) {
  ExtraViewsResult& result = plant.extra_views;
  const PlantBox& box = plant.box;
  const std::string where = "scan: plant " + std::to_string(box.id) + " extra views";
  // The extra sweeps come closer to the plant than the top passes (lowered, or from the side): they are checked
  // against the top passes' scan too, not only the coarse map (a thin leaf edge the Kinect missed, found by a
  // lowered pass with the wrist: the mock-up, in simulation). The scan stays among the obstacles until fusion.
  const std::vector<Eigen::Vector3d> map = motion_.obstacles();
  std::vector<Eigen::Vector3d> seen;
  seen.reserve(scan.size());
  for (const auto& p : scan) seen.emplace_back(p.x, p.y, p.z);
  std::vector<Eigen::Vector3d> obstacles = map;
  obstacles.insert(obstacles.end(), seen.begin(), seen.end());
  motion_.setObstacles(obstacles);
  ViewGainModel model(config_.extra_view_voxel_m, config_.extra_view_seen_within_m, config_.profilometer);
  model.addOccupied(map);
  // What lies in the plant's region and the scan has not seen: the region is the box the passes cover, from its
  // lowest map point up (the pot's rim and the soil under the canopy included: they are what a view under the
  // leaves also sees, and they stop rays alike).
  model.addTargets(map, box.min_m, box.max_m);
  model.markSeen(seen);  // occupied, and the targets it explains are none
  // Space no sensor saw under the top leaves, where leaves neither map holds may be: a view that reaches it counts.
  const bool unknown_counts = config_.coverage.shadow_depth_m > 0.0;
  if (unknown_counts) model.setUnknown(observed_.unknownPoints(plant.coverage.region, kinect()));
  result.unseen_before_m2 = result.unseen_after_m2 = model.targets() * model.voxelArea();
  std::vector<CandidateSweep> candidates = extraViewCandidates(box, sweep_axis);
  result.candidates = candidates.size();
  std::vector<char> tried(candidates.size(), 0);
  const size_t top_points = scan.size();  // the extra sweeps' points are appended after the top passes'
  const double motion_at_start = motion_.robotMotionS();
  const CandidateSweep* last_swept = nullptr;
  for (;;) {
    const double left_s = config_.extra_views_budget_s - (motion_.robotMotionS() - motion_at_start);
    const Eigen::Vector3d scanner_now =
        (motion_.kinematics().forward(motion_.hardware().joints()) * T_flange_profilometer_).translation();
    const ExtraViewChoice next =
        nextExtraView(candidates, tried, model, scanner_now, left_s, sweep_speed_mps_, config_);
    if (next.index < 0) break;
    tried[next.index] = 1;
    ++result.tried;
    const CandidateSweep& c = candidates[next.index];
    SweepMotion sweep;
    sweep.direction_base = c.direction;
    sweep.length_m = c.length_m;
    sweep.speed_mps = sweep_speed_mps_;
    sweep.accel_mps2 = sweep.decel_mps2 = config_.scan_accel_mps2;
    auto swept = sweepFrom(c.T_base_scanner, sweep, crop);
    if (!swept) {
      if (motion_.mustStop()) return swept.failure();
      events_.say(where + ": " + c.kind + " not swept: " + swept.error());
      continue;
    }
    ++result.swept;
    last_swept = &c;
    std::vector<Eigen::Vector3d> added;
    added.reserve(swept->points.size());
    for (const Eigen::Vector3f& p : swept->points) {
      scan.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      added.push_back(p.cast<double>());
    }
    plant.scan_lines += swept->lines;
    result.points += added.size();
    const double unseen_before = model.targets() * model.voxelArea();
    model.markSeen(added);
    if (unknown_counts) model.setUnknown(observed_.unknownPoints(plant.coverage.region, kinect()));
    result.unseen_after_m2 = model.targets() * model.voxelArea();
    const std::string text = c.kind + ": predicted " + formatFixed(next.area_m2 * 1e4, 0) + " cm^2 in ~" +
                             formatFixed(next.time_s, 1) + " s; " + std::to_string(added.size()) + " points, " +
                             formatFixed((unseen_before - result.unseen_after_m2) * 1e4, 0) +
                             " cm^2 of unseen map now seen";
    result.sweeps.push_back(text);
    events_.say(where + ": " + text);
  }
  // A lowered or tilted sweep can end deep among the plants, where the planner's grid cuts the arm off from the
  // roadmap: every later move (the next plant, the whole probing stage) would then fail "start not connected".
  // The last sweep is retraced to its start, a pose the planner reached (the same straight line, checked again).
  if (last_swept) {
    if (auto status = retraceLastSweep(motion_, events_, *last_swept, where); !status) return status;
  }
  result.motion_s = motion_.robotMotionS() - motion_at_start;
  if (last_swept) top_pass_scans_[box.id].assign(scan.begin(), scan.begin() + top_points);
  events_.say(where + ": " + std::to_string(result.swept) + " of " + std::to_string(result.candidates) +
              " candidate sweeps swept (" + std::to_string(result.tried) + " tried) in " +
              formatFixed(result.motion_s, 1) + " s of motion; map area the scan has not seen " +
              formatFixed(result.unseen_before_m2 * 1e4, 0) + " -> " + formatFixed(result.unseen_after_m2 * 1e4, 0) +
              " cm^2");
  return Status::Ok();
}

Status PlantScanner::reachLeaves(PlantResult& plant, int sweep_axis, const std::vector<LeafToReach>& leaves,
                                 const CropBox& crop, pcl::PointCloud<pcl::PointXYZ>& scan) {
  ReachSweepsResult& result = plant.reach_sweeps;
  result.leaves = leaves.size();
  if (leaves.empty() || !config_.reach_revisited_leaves || !(config_.extra_view_lowering_m > 0.0)) {
    return Status::Ok();
  }
  const std::string where = "scan: plant " + std::to_string(plant.box.id) + " leaves to reach";
  const int line_axis = 1 - sweep_axis;
  const std::vector<SweepPass> passes = sweepPasses(plant.box, sweep_axis);
  const DeepLeaves deep = deepLeavesPerPass(passes, leaves, line_axis, config_.profilometer.max_range_m);
  // The lowered sweeps come closer to the plant than the top passes: checked against the scan too (extraViews).
  std::vector<Eigen::Vector3d> obstacles = motion_.obstacles();
  obstacles.reserve(obstacles.size() + scan.size());
  for (const auto& p : scan) obstacles.emplace_back(p.x, p.y, p.z);
  bool obstacles_set = false;
  const double motion_at_start = motion_.robotMotionS();
  std::optional<CandidateSweep> last_swept;
  for (size_t i = 0; i < passes.size(); ++i) {
    if (deep.ids[i].empty()) continue;
    result.too_deep += deep.ids[i].size();
    if (!obstacles_set) {
      motion_.setObstacles(obstacles);
      obstacles_set = true;
    }
    std::string ids;
    for (int64_t id : deep.ids[i]) ids += (ids.empty() ? "" : ", ") + std::to_string(id);
    // As little lower as reaches the leaves first (the top leaves stay farther from the scanner), then lower in
    // steps up to extra_view_lowering_m: a height at which no start and line are free (a wrist singularity along the
    // line, a leaf in the way) is often free a little higher or lower.
    constexpr double kLoweringStepM = 0.02;
    const double max_lowering = config_.extra_view_lowering_m;
    std::vector<double> lowerings;
    for (double l = std::min(std::ceil(deep.lowering_m[i] * 100.0) / 100.0, max_lowering); l < max_lowering - 1e-9;
         l += kLoweringStepM) {
      lowerings.push_back(l);
    }
    lowerings.push_back(max_lowering);
    std::optional<CandidateSweep> chosen;
    Result<SweepScan> swept = Error{"not tried"};
    std::string failures;
    for (double lowering : lowerings) {
      const CandidateSweep c = loweredSweep(passes[i], lowering, i);
      SweepMotion sweep;
      sweep.direction_base = c.direction;
      sweep.length_m = c.length_m;
      sweep.speed_mps = sweep_speed_mps_;
      sweep.accel_mps2 = sweep.decel_mps2 = config_.scan_accel_mps2;
      swept = sweepFrom(c.T_base_scanner, sweep, crop);
      if (swept) {
        chosen = c;
        break;
      }
      if (motion_.mustStop()) return swept.failure();
      failures += (failures.empty() ? "" : "; ") + c.kind + ": " + swept.error();
    }
    if (!chosen) {
      events_.say(where + ": pass " + std::to_string(i + 1) + " for leaf " + ids + " not swept lower: " + failures);
      continue;
    }
    const CandidateSweep& c = *chosen;
    const std::string what = c.kind + " for leaf " + ids;
    ++result.swept;
    last_swept = c;
    for (const Eigen::Vector3f& p : swept->points) scan.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    plant.scan_lines += swept->lines;
    result.points += swept->points.size();
    const std::string text = what + ": " + std::to_string(swept->points.size()) + " points";
    result.sweeps.push_back(text);
    events_.say(where + ": " + text);
  }
  if (last_swept) {
    if (auto status = retraceLastSweep(motion_, events_, *last_swept, where); !status) return status;
  }
  result.motion_s = motion_.robotMotionS() - motion_at_start;
  if (result.too_deep > 0) {
    events_.say(where + ": " + std::to_string(result.too_deep) + " of " + std::to_string(result.leaves) +
                " beyond the top passes' range, " + std::to_string(result.swept) + " lowered sweep(s) in " +
                formatFixed(result.motion_s, 1) + " s of motion");
  }
  return Status::Ok();
}

const pcl::PointCloud<pcl::PointXYZ>* PlantScanner::topPassScan(int box_id) const {
  auto it = top_pass_scans_.find(box_id);
  return it == top_pass_scans_.end() ? nullptr : &it->second;
}

Result<SweepScan> PlantScanner::sweepFrom(const Isometry& T_base_scanner, SweepMotion motion, const CropBox& crop) {
  SweepPass pass;
  pass.T_base_scanner = T_base_scanner;
  pass.motion = motion;
  auto q_start = moveToSweepStart(pass);
  if (!q_start) return Error{q_start.error()};
  pass.motion.T_base_flange_start = motion_.kinematics().forward(*q_start);
  pass.motion.q_start = *q_start;
  return sweepAlong(pass, crop);
}

}  // namespace leaf_probe
