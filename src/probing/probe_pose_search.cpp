#include "leaf_probe/probing/probe_pose_search.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_set>

namespace leaf_probe {

namespace {

/// An arm shape: the joints wrapped to (-pi, pi] on a 1e-6 rad grid (2 pi variants of one shape share it).
using ShapeKey = std::array<int64_t, kNumJoints>;
struct ShapeKeyHash {
  size_t operator()(const ShapeKey& k) const {
    size_t h = 0;
    for (int64_t v : k) h = h * 1000003u ^ static_cast<size_t>(v);
    return h;
  }
};
ShapeKey shapeOf(const JointVector& q) {
  constexpr double kGridRad = 1e-6;
  ShapeKey key;
  for (int j = 0; j < kNumJoints; ++j) key[j] = std::llround(std::remainder(q[j], 2.0 * M_PI) / kGridRad);
  return key;
}

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kMinNormalNorm = 1e-6;
/// Weight of joint motion in the ranking, metres per radian: small, it separates solutions whose frame origins
/// coincide (2 pi variants, wrist 3).
constexpr double kJointTieBreakMPerRad = 0.01;
/// Added to solutions outside the preferred (roadmap sampling) ranges: they are used only when nothing inside is.
constexpr double kOutsidePreferredPenaltyM = 100.0;

/// Any unit vector perpendicular to `axis`.
Eigen::Vector3d perpendicular(const Eigen::Vector3d& axis) {
  const Eigen::Vector3d helper = std::abs(axis.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  return axis.cross(helper).normalized();
}
}  // namespace

ProbePoseSearch::ProbePoseSearch(const UrKinematics& kinematics, const JointLimits& limits,
                                 const ProbePoseSearchConfig& config)
    : kinematics_(kinematics), limits_(limits), config_(config) {}

std::vector<ProbePose> ProbePoseSearch::candidatePoses(const Eigen::Vector3d& target, const Eigen::Vector3d& normal,
                                                       const ProbeSpec& spec) const {
  std::vector<ProbePose> poses;
  const Eigen::Vector3d n = normal.normalized();
  const double tilt_rad = (90.0 - spec.approach_angle_deg) * kDegToRad;
  const bool oblique = std::abs(tilt_rad) > 1e-9;
  const Eigen::Vector3d u0 = perpendicular(n);
  const int azimuth_steps =
      oblique ? std::max(1, static_cast<int>(std::round(360.0 / config_.tilt_azimuth_step_deg))) : 1;
  const int rotation_steps = std::max(1, static_cast<int>(std::round(360.0 / config_.rotation_step_deg)));
  for (int ia = 0; ia < azimuth_steps; ++ia) {
    const double azimuth_deg = ia * config_.tilt_azimuth_step_deg;
    const Eigen::Vector3d lean = Eigen::AngleAxisd(azimuth_deg * kDegToRad, n) * u0;
    // Probe axis (flange z) points from the tip into the leaf.
    const Eigen::Vector3d axis = -(std::cos(tilt_rad) * n + std::sin(tilt_rad) * lean).normalized();
    const Eigen::Vector3d tip = target - spec.standoff_m * axis;
    const Eigen::Vector3d x0 = perpendicular(axis);
    for (int ir = 0; ir < rotation_steps; ++ir) {
      const double rotation_deg = ir * config_.rotation_step_deg;
      const Eigen::Vector3d x = Eigen::AngleAxisd(rotation_deg * kDegToRad, axis) * x0;
      ProbePose pose;
      pose.T_base_probe.linear().col(0) = x;
      pose.T_base_probe.linear().col(1) = axis.cross(x);
      pose.T_base_probe.linear().col(2) = axis;
      pose.T_base_probe.translation() = tip;
      // Eq. 4: the probe frame is the flange frame moved to the tip.
      pose.T_base_flange = pose.T_base_probe * Eigen::Translation3d(-config_.tip_in_flange_m);
      pose.rotation_deg = rotation_deg;
      pose.tilt_azimuth_deg = oblique ? azimuth_deg : 0.0;
      poses.push_back(pose);
    }
  }
  return poses;
}

std::optional<std::vector<JointVector>> ProbePoseSearch::walkUpAxis(const ProbePose& pose, const JointVector& q_from,
                                                                    double from_m, double to_m,
                                                                    const ValidityCheck& is_valid,
                                                                    std::optional<JointVector>* failed) const {
  const Eigen::Vector3d axis = pose.T_base_probe.linear().col(2);
  const int steps = std::max(1, static_cast<int>(std::ceil((to_m - from_m) / config_.approach_step_m)));
  JointVector q_previous = q_from;
  std::vector<JointVector> walked;
  for (int i = 1; i <= steps; ++i) {
    Isometry T_base_flange = pose.T_base_flange;
    T_base_flange.translation() -= (from_m + (to_m - from_m) * i / steps) * axis;
    auto solutions = kinematics_.inverse(T_base_flange, limits_);
    if (!solutions) return std::nullopt;
    auto q = nearestSolution(*solutions, q_previous);
    if (!q || (*q - q_previous).cwiseAbs().maxCoeff() > config_.max_joint_step_rad) return std::nullopt;
    if (!is_valid(*q)) {
      if (failed) *failed = *q;
      return std::nullopt;
    }
    q_previous = *q;
    walked.push_back(*q);
  }
  return walked;
}

std::optional<std::vector<JointVector>> ProbePoseSearch::checkApproach(const ProbePose& pose,
                                                                       const JointVector& q_probe,
                                                                       const ValidityCheck& is_valid,
                                                                       std::optional<JointVector>* failed) const {
  auto up = walkUpAxis(pose, q_probe, 0.0, config_.approach_distance_m, is_valid, failed);
  if (!up) return std::nullopt;
  std::vector<JointVector> path(up->rbegin(), up->rend());
  path.push_back(q_probe);
  return path;
}

std::optional<ProbePose> ProbePoseSearch::extendApproach(const ProbePose& pose, double extra_m,
                                                         const ValidityCheck& is_valid) const {
  if (pose.approach_path.empty() || !(extra_m > 0.0)) return std::nullopt;
  // From just above the current approach pose upwards.
  auto above = walkUpAxis(pose, pose.approach_path.front(), config_.approach_distance_m,
                          config_.approach_distance_m + extra_m, is_valid);
  if (!above) return std::nullopt;
  ProbePose extended = pose;
  extended.approach_path.assign(above->rbegin(), above->rend());
  extended.approach_path.insert(extended.approach_path.end(), pose.approach_path.begin(), pose.approach_path.end());
  extended.q_approach = extended.approach_path.front();
  return extended;
}

Result<std::vector<ProbePose>> ProbePoseSearch::findRanked(const Eigen::Vector3d& target, const Eigen::Vector3d& normal,
                                                           const ProbeSpec& spec, const JointVector& reference,
                                                           const ValidityCheck& is_valid, size_t max_results,
                                                           ProbePoseSearchStats* stats, bool preferred_only,
                                                           double min_separation_rad) const {
  if (!target.allFinite() || !normal.allFinite() || normal.norm() < kMinNormalNorm) {
    return Error{"probe target or normal is not finite or the normal is zero"};
  }
  if (!reference.allFinite()) return Error{"reference configuration is not finite"};
  ProbePoseSearchStats local;
  ProbePoseSearchStats& s = stats ? *stats : local;
  s = {};

  // Rank every IK solution of every candidate pose by cost (cheap), then collision-check in that order until
  // enough valid ones are found (the checks are the expensive part).
  struct Ranked {
    double cost;
    size_t pose;
    JointVector q;
  };
  const std::vector<ProbePose> poses = candidatePoses(target, normal, spec);
  std::vector<Ranked> ranked;
  const auto reference_origins = kinematics_.frameOrigins(reference);
  for (size_t i = 0; i < poses.size(); ++i) {
    ++s.poses_tried;
    auto solutions = kinematics_.inverse(poses[i].T_base_flange, limits_);
    if (!solutions) continue;
    for (const JointVector& q : *solutions) {
      ++s.ik_solutions;
      // Cable twist: the last wrist joint may turn at most this far from where it is.
      if (std::abs(q[5] - reference[5]) > config_.max_wrist_rotation_rad) continue;
      // Travel of the DH frame origins (the planner's metric), joint motion to tell 2 pi variants apart, and
      // a penalty outside the roadmap's sampling ranges, where the planner connects poorly.
      const auto origins = kinematics_.frameOrigins(q);
      double cost = (q - reference).cwiseAbs().sum() * kJointTieBreakMPerRad;
      for (int f = 0; f < kNumFrames; ++f) cost += (origins[f] - reference_origins[f]).norm();
      if (config_.motion_time_weight_m_per_s > 0.0) {
        cost += config_.motion_time_weight_m_per_s * moveTime(reference, q, config_.motion);
      }
      if (!config_.preferred.contains(q)) {
        if (preferred_only) continue;
        cost += kOutsidePreferredPenaltyM;
      }
      ranked.push_back({cost, i, q});
    }
  }
  std::sort(ranked.begin(), ranked.end(), [](const Ranked& a, const Ranked& b) { return a.cost < b.cost; });
  // The joint limits span 4 pi, so most solutions come as 2 pi variants of one arm shape (up to 32 each: 9,216 of
  // 18,432 solutions of 36 poses within the wrist band are ~290 shapes). The collision tests see only the shape, so
  // a shape found colliding (at the probing pose, or on the approach, which walks up the axis the same way from
  // each variant) is not tested again; a variant that fails for its own reasons (the walk leaving the limits) is
  // not remembered. Unreachable targets cost a thirtieth of what they did, and the result is the same.
  std::unordered_set<ShapeKey, ShapeKeyHash> colliding_shapes;
  std::vector<ProbePose> found;
  for (const Ranked& r : ranked) {
    if (found.size() >= max_results) break;
    if (min_separation_rad > 0.0 && std::any_of(found.begin(), found.end(), [&](const ProbePose& f) {
          return (f.q_probe - r.q).cwiseAbs().maxCoeff() <= min_separation_rad;
        })) {
      continue;
    }
    const ShapeKey shape = shapeOf(r.q);
    if (colliding_shapes.count(shape) != 0) {
      ++s.invalid_solutions;
      continue;
    }
    if (!is_valid(r.q)) {
      ++s.invalid_solutions;
      if (!s.first_rejected) s.first_rejected = r.q;
      colliding_shapes.insert(shape);
      continue;
    }
    std::optional<JointVector> failed_step;
    auto approach = checkApproach(poses[r.pose], r.q, is_valid, &failed_step);
    if (!approach) {
      ++s.invalid_solutions;
      if (failed_step) colliding_shapes.insert(shape);
      if (!s.first_rejected && failed_step) {
        s.first_rejected = failed_step;
        s.first_rejected_on_approach = true;
      }
      continue;
    }
    ProbePose pose = poses[r.pose];
    pose.q_probe = r.q;
    pose.q_approach = approach->front();
    pose.approach_path = std::move(*approach);
    found.push_back(std::move(pose));
  }
  if (!found.empty()) return found;
  if (s.ik_solutions == 0) {
    return Error{"unreachable: no IK solution within the joint limits for any of " + std::to_string(s.poses_tried) +
                 " probe poses"};
  }
  return Error{"in collision: all " + std::to_string(ranked.size()) + " IK solutions (of " +
               std::to_string(s.ik_solutions) + ", " + std::to_string(s.poses_tried) +
               " probe poses) within the wrist band collide at the probing pose or on the approach"};
}

Result<ProbePose> ProbePoseSearch::find(const Eigen::Vector3d& target, const Eigen::Vector3d& normal,
                                        const ProbeSpec& spec, const JointVector& reference,
                                        const ValidityCheck& is_valid, ProbePoseSearchStats* stats) const {
  auto ranked = findRanked(target, normal, spec, reference, is_valid, 1, stats);
  if (!ranked) return Error{ranked.error()};
  return ranked->front();
}

}  // namespace leaf_probe
