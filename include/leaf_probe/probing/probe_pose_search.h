// Probing-pose search (paper, "Probing pose determination"; docs/architecture.md section 1, step 6).
//
// The probe spec fixes the probe axis relative to the leaf normal (approach angle) and the tip's stand-off; the
// rotation about the probe axis is free, so candidates rotate about it in fixed steps (10 deg in the paper), and
// for oblique probes the direction the probe leans towards (tilt azimuth) is free as well. Each candidate
// probe pose gives the flange pose by Eq. 4 (T_base_flange = T_base_probe * Trans(-tip)), which goes through the
// analytic IK. Among the collision-free solutions whose wrist 3 turns at most max_wrist_rotation_rad (cable twist)
// the one the arm reaches with the least travel wins: the summed displacement of the DH frame origins from the
// reference (the planner's edge metric) plus, weighted, the joint motion time from the reference (continuity: no
// wrist turn or branch change beyond what the pose needs), preferring solutions inside the roadmap's sampling
// ranges. (The paper
// ranks by the least wrist-3 rotation; with every IK branch and 2 pi variant in play that alone picks far-away
// branches.)
//
// Besides the probing configuration the search returns an approach configuration backed off along the probe axis:
// the planner (whose 4 cm grid cannot resolve a 6 mm stand-off) plans to it, and the last straight-line approach
// is checked here, densely, with the exact validity check.
#pragma once

#include <functional>
#include <optional>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/planning/motion_time.h"
#include "leaf_probe/probing/probe_spec.h"
#include "leaf_probe/robot/ur_kinematics.h"

namespace leaf_probe {

struct ProbePoseSearchConfig {
  double rotation_step_deg = 10.0;       ///< about the probe axis (paper)
  double tilt_azimuth_step_deg = 30.0;   ///< where an oblique probe leans (ignored at 90 deg)
  double approach_distance_m = 0.10;     ///< approach pose: the tip backed off along the probe axis
  double approach_step_m = 0.005;        ///< sampling of the straight final approach
  double max_joint_step_rad = 0.2;       ///< larger jumps between approach samples mean an IK branch switch
  double max_wrist_rotation_rad = M_PI;  ///< the last joint turns at most this far (sensor cables)
  /// Solutions inside these ranges are preferred (the roadmap's sampling ranges: the planner connects there).
  JointLimits preferred;
  Eigen::Vector3d tip_in_flange_m{0.0866, 0.0268, 0.2485};  ///< TCP calibration result (paper)
  /// Continuity: the ranking adds this many metres per second of the synchronised joint motion time from the
  /// reference (planning/motion_time.h), so a solution that spins a wrist or swings a joint further than another
  /// loses to it even when the frame origins move alike. 0 = frame-origin travel only.
  double motion_time_weight_m_per_s = 0.0;
  MotionLimits motion;
};

struct ProbePose {
  Isometry T_base_probe = Isometry::Identity();   ///< probe frame: origin at the tip, z along the probe axis
  Isometry T_base_flange = Isometry::Identity();  ///< Eq. 4
  JointVector q_probe = JointVector::Zero();      ///< configuration at the probing pose
  JointVector q_approach = JointVector::Zero();   ///< configuration at the approach pose (plan to this)
  /// The checked straight approach, q_approach first, q_probe last, one configuration every approach_step_m:
  /// execute this (not a joint-space interpolation, which would leave the checked line).
  std::vector<JointVector> approach_path;
  double rotation_deg = 0.0;
  double tilt_azimuth_deg = 0.0;
};

struct ProbePoseSearchStats {
  int poses_tried = 0;        ///< probe poses generated
  int ik_solutions = 0;       ///< IK solutions found over all poses
  int invalid_solutions = 0;  ///< rejected: in collision (probing pose or approach)
  /// The configuration that failed first, in ranking order: the best-ranked solution at its probing pose, or the
  /// step of its approach that collided (on_approach). Lets a caller say what is in the way.
  std::optional<JointVector> first_rejected;
  bool first_rejected_on_approach = false;
};

class ProbePoseSearch {
 public:
  /// True if the configuration is collision-free (self, chamber and obstacles). Must be thread-safe, and must see
  /// only the arm's shape: 2 pi variants of a configuration get the same answer (findRanked tests a colliding
  /// shape once).
  using ValidityCheck = std::function<bool(const JointVector&)>;

  ProbePoseSearch(const UrKinematics& kinematics, const JointLimits& limits, const ProbePoseSearchConfig& config);

  /// Candidate probe-tip poses for a leaf point and outward normal, in the order they are tried.
  std::vector<ProbePose> candidatePoses(const Eigen::Vector3d& target, const Eigen::Vector3d& normal,
                                        const ProbeSpec& spec) const;

  /// Up to `max_results` collision-free probing poses, best first, or the reason there is none. With
  /// `preferred_only`, solutions outside the preferred ranges are not considered. With `min_separation_rad` > 0
  /// a solution is kept only if some joint differs by more than that from every one kept before it (distinct
  /// choices: other rotations about the probe axis, other branches, rather than neighbours of the best).
  Result<std::vector<ProbePose>> findRanked(const Eigen::Vector3d& target, const Eigen::Vector3d& normal,
                                            const ProbeSpec& spec, const JointVector& reference,
                                            const ValidityCheck& is_valid, size_t max_results,
                                            ProbePoseSearchStats* stats = nullptr, bool preferred_only = false,
                                            double min_separation_rad = 0.0) const;

  /// The pose with its straight approach backed off `extra_m` further along the probe axis (same steps, same IK
  /// branch, every step checked), so the approach pose can stand above what the planner's coarser occupancy
  /// holds around a leaf under other leaves; nullopt when a step collides or leaves the branch.
  std::optional<ProbePose> extendApproach(const ProbePose& pose, double extra_m, const ValidityCheck& is_valid) const;

  /// The best collision-free probing pose, or the reason there is none (unreachable, all in collision, bad input).
  Result<ProbePose> find(const Eigen::Vector3d& target, const Eigen::Vector3d& normal, const ProbeSpec& spec,
                         const JointVector& reference, const ValidityCheck& is_valid,
                         ProbePoseSearchStats* stats = nullptr) const;

 private:
  /// Follows the straight approach from the probing configuration back to the approach pose on one IK branch.
  /// `failed` (optional) gets the step's configuration that collided, if one did.
  std::optional<std::vector<JointVector>> checkApproach(const ProbePose& pose, const JointVector& q_probe,
                                                        const ValidityCheck& is_valid,
                                                        std::optional<JointVector>* failed = nullptr) const;
  /// The configurations with the tip backed off along the probe axis from `from_m` (exclusive, q_from there) to
  /// `to_m`, one every approach_step_m on q_from's IK branch, each checked; nullopt on a collision (`failed` gets
  /// that configuration), a branch jump or no IK.
  std::optional<std::vector<JointVector>> walkUpAxis(const ProbePose& pose, const JointVector& q_from, double from_m,
                                                     double to_m, const ValidityCheck& is_valid,
                                                     std::optional<JointVector>* failed = nullptr) const;

  const UrKinematics& kinematics_;
  JointLimits limits_;
  ProbePoseSearchConfig config_;
};

}  // namespace leaf_probe
