// The contact audit of a simulated job against the true scene, from the arm's TRUE executed motion: a stream of true
// joint samples (the fake controller's joint states, or any other recording of the simulated arm) is interpolated
// so finely that no box corner or reference point of the true robot geometry moves more than `max_step_m` between
// two checks, and every check tests the exact link boxes against points sampled on every true surface (leaves,
// stems, pots, walls) and for self-collision. The stream is cut into motions at standstills; a contact is named
// (which link box, which true surface, where). The same truth scores a probe: the true flange at the instant the
// instrument fired, with the world's true tip, against the true leaf. Used only to score; the pipeline never sees
// it (docs/sim.md).
#pragma once

#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/planning/path_validator.h"
#include "leaf_probe/probing/probe_spec.h"
#include "leaf_probe/sim/ground_truth.h"
#include "leaf_probe/sim/scene.h"
#include "leaf_probe/sim/world.h"

namespace YAML {
class Node;
}

namespace leaf_probe {

/// Points on every surface of `mesh` (leaves, stems, pots, walls), at most `spacing_m` apart.
std::vector<Eigen::Vector3d> sampleSurfaces(const TriangleMesh& mesh, double spacing_m);

/// The scene's true surfaces as the audit sees them: sampled points for the box test, and every surface with its
/// label to name what a contact touched.
class TrueSurfaces {
 public:
  static Result<std::unique_ptr<TrueSurfaces>> create(const Scene& scene, double spacing_m);

  const ObstaclePoints& points() const { return points_; }
  /// "the box of <link> touches plant2/leaf5 at (x, y, z)" for the first moving box of `arm` at `q` that holds a
  /// surface point, or empty when none does. `box_names` (optional, same order as arm.boxes()) names the boxes.
  std::string describeContact(const ArmModel& arm, const JointVector& q,
                              const std::vector<std::string>& box_names = {}) const;

 private:
  TrueSurfaces(std::vector<Eigen::Vector3d> samples, std::unique_ptr<GroundTruth> all);
  std::vector<Eigen::Vector3d> samples_;
  ObstaclePoints points_;
  std::unique_ptr<GroundTruth> all_;
};

/// The true robot geometry: the URDF's link boxes with the sensing unit (Kinect, profilometer, probe tip) at the
/// world's TRUE mounts rather than the CAD or calibrated ones.
Result<std::unique_ptr<CollisionModelArm>> trueArmModel(const std::string& urdf_xml, const WorldConfig& world,
                                                        const JointLimits& limits);

struct MotionAuditorConfig {
  /// Interpolation: no box corner or reference point moves more than this between two checks.
  double max_step_m = 0.003;
  /// Spacing of the points sampled on the true surfaces.
  double surface_spacing_m = 0.004;
  /// Below this joint speed (every joint) the arm stands still.
  double standstill_rad_s = 0.002;
  /// A motion ends when the arm has stood still this long (a path's waypoints stop it for a tick only).
  double standstill_s = 0.1;
  /// True samples kept to look up where the arm was (probe scoring).
  double history_s = 120.0;
  /// Contacts kept with their description (every contact is counted).
  int max_contacts = 50;
};

/// Reads the `sim_auditor:` section (strict).
Result<MotionAuditorConfig> loadMotionAuditorConfig(const YAML::Node& node, const std::string& file);

struct AuditContact {
  size_t motion = 0;   ///< 1-based motion number
  double time_s = 0;   ///< first contact of that motion, stream time
  std::string detail;  ///< what touched what, where
};

struct MotionAuditReport {
  size_t motions = 0;                  ///< motions started (cut at standstills)
  size_t samples = 0;                  ///< configurations checked (true samples and interpolated ones)
  size_t true_samples = 0;             ///< joint samples received
  size_t colliding_motions = 0;        ///< motions with at least one checked configuration in contact
  size_t contact_samples = 0;          ///< checked configurations in contact (scene or self)
  double max_gap_s = 0.0;              ///< largest time between two true samples while the arm moved
  double max_step_m = 0.0;             ///< largest motion of a tracked point between two checks
  double first_s = 0.0, last_s = 0.0;  ///< stream time of the first and last sample
  std::vector<AuditContact> contacts;  ///< the first contact of each colliding motion (at most max_contacts)
};

struct ProbeScore {
  double position_error_m = 0.0;
  double angle_error_deg = 0.0;
};

/// Not thread-safe: one caller feeds samples and asks (the node serialises its callbacks).
class MotionAuditor {
 public:
  /// `arm`: the true robot geometry; `surfaces`: the true scene; `leaves`: the true leaves (scoring); `world`: the
  /// true tip. All must outlive the auditor.
  MotionAuditor(const MotionAuditorConfig& config, const CollisionModelArm& arm, const TrueSurfaces& surfaces,
                const GroundTruth& leaves, const WorldConfig& world);

  /// One true joint sample at stream time `t_s` (seconds, increasing). A sample older than the last one starts the
  /// stream anew (a restarted clock); the counts stay.
  void addSample(double t_s, const JointVector& q);
  const MotionAuditReport& report() const { return report_; }
  /// Forgets counts and contacts (a new job starts); the history for scoring stays.
  void resetCounts();
  /// The scene changed (a block moved in the simulated world): later samples are checked and probes scored against
  /// these; the counts and the history stay. Both must outlive the auditor (or the next setScene).
  void setScene(const TrueSurfaces& surfaces, const GroundTruth& leaves);

  /// The true joints at `t_s`, interpolated between the samples around it; the latest sample when `t_s` lies at
  /// most `standstill_s` beyond it and the arm stood still; nullopt outside the kept history.
  std::optional<JointVector> jointsAt(double t_s) const;
  /// Where the probe really was at `t_s` (true joints, true tip) against the true leaf at `target_m`: the error of
  /// the stand-off along the probe axis and of the angle to the leaf (as the in-process path scores). Fails when
  /// there are no true joints for `t_s` or `target_m` is not on a true leaf.
  Result<ProbeScore> scoreProbe(double t_s, const Eigen::Vector3d& target_m, const ProbeSpec& spec) const;

 private:
  void check(const JointVector& from, const JointVector& to, double t_s);

  MotionAuditorConfig config_;
  const CollisionModelArm& arm_;
  const TrueSurfaces* surfaces_;
  const GroundTruth* leaves_;
  WorldConfig world_;
  PathValidator validator_;
  std::vector<std::string> box_names_;
  std::deque<std::pair<double, JointVector>> history_;
  bool moving_ = false;
  bool motion_touched_ = false;
  double still_s_ = 0.0;
  MotionAuditReport report_;
};

}  // namespace leaf_probe
