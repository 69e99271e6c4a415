// ArmModel backed by the robot area's URDF-based CollisionModel (the production arm). The identity hashed into
// roadmap files is the URDF text plus the operating joint limits.
#pragma once

#include <cmath>
#include <memory>
#include <string>

#include "leaf_probe/common/result.h"
#include "leaf_probe/planning/arm_model.h"
#include "leaf_probe/robot/collision_model.h"
#include "leaf_probe/robot/robot_config.h"

namespace leaf_probe {

class CollisionModelArm : public ArmModel {
 public:
  CollisionModelArm(CollisionModel model, const std::string& urdf_text, const JointLimits& limits);

  /// Loads config/robot.yaml (strict) and the URDF it names.
  static Result<std::unique_ptr<CollisionModelArm>> fromRobotConfigFile(const std::string& robot_yaml,
                                                                        RobotConfig* config_out = nullptr);

  std::array<Isometry, kNumFrames> framesInBase(const JointVector& q) const override;
  const std::vector<ArmBox>& boxes() const override { return boxes_; }
  bool inSelfCollision(const JointVector& q) const override;
  /// Every self-collision test (moving pairs and against the fixed parts) keeps the boxes this far apart; part of
  /// identity() (a roadmap built with another clearance is refused). 0 (default): the boxes as they are.
  void setSelfClearance(double clearance_m);
  double selfClearance() const { return self_clearance_m_; }
  /// The tests against the fixed parts (mobile base, chamber walls) keep the moving boxes this far from them instead
  /// (the links' clearance is then between links only); part of identity(). Unset (default): the links'.
  void setFixedClearance(double clearance_m);
  double fixedClearance() const { return fixed_clearance_set_ ? fixed_clearance_m_ : self_clearance_m_; }
  bool inSelfCollision(const std::vector<Obb>& moving_in_base) const override;
  /// Pairwise: for two moving boxes only the joints between their frames move one relative to the other, so only
  /// the distal box is grown, by half its relative motion bound; against fixed parts the moving box is grown by
  /// half its absolute bound. (Growing every box by its absolute bound would make nearby links of a resting arm
  /// "collide".)
  bool inSelfCollisionNear(const JointVector& q, const JointVector& dq_segment, const MotionBound& bound,
                           std::vector<Obb>& scratch) const override;
  /// The verdict of the default (every sample tested with inSelfCollisionNear), found hierarchically over spans of
  /// samples shared by all pairs: at a span's middle sample each pair's tested box is grown to cover every sample
  /// of the span (its relative motion over the span plus the per-sample growth); a pair separated there (gap lower
  /// bound, then the exact OBB test) is cleared for the whole span, the others get the per-sample test at the
  /// middle and go on in both halves, breadth first. Boxes are placed once per visited span for all pairs.
  bool edgeSelfCollisionFree(const JointVector& a, const JointVector& b, int segments, const MotionBound& bound,
                             std::vector<Obb>& scratch) const override;
  /// The previous implementation (reference for tests and the benchmark): a pair whose boxes are at least `gap`
  /// apart (a lower bound: centre of one box to the other box minus its corner radius, either way round) is not
  /// tested again for the next gap / (its relative motion per step) samples: the gap cannot close sooner.
  bool edgeSelfCollisionFreeSkipping(const JointVector& a, const JointVector& b, int segments, const MotionBound& bound,
                                     std::vector<Obb>& scratch) const;
  const JointLimits& limits() const override { return limits_; }
  const std::string& identity() const override { return identity_; }
  const std::vector<Obb>& fixedBoxes() const override { return model_.fixedBoxes(); }
  std::string describeSelfCollision(const JointVector& q) const override {
    auto pair = model_.firstCollision(q);
    if (pair) return pair->first + " touches " + pair->second;
    return (self_clearance_m_ > 0.0 || fixedClearance() > 0.0) && inSelfCollision(q)
               ? "two links closer than " + std::to_string(static_cast<int>(std::lround(self_clearance_m_ * 1e3))) +
                     " mm or a link closer than " +
                     std::to_string(static_cast<int>(std::lround(fixedClearance() * 1e3))) +
                     " mm to a fixed part (mobile base, chamber walls)"
               : "";
  }

  const CollisionModel& model() const { return model_; }

 private:
  CollisionModel model_;
  JointLimits limits_;
  std::vector<ArmBox> boxes_;
  std::string identity_;
  std::string base_identity_;  ///< the URDF and limits, before the clearances
  double self_clearance_m_ = 0.0;
  double fixed_clearance_m_ = 0.0;
  bool fixed_clearance_set_ = false;  ///< unset: the fixed parts get the links' clearance
  void updateIdentity();
  struct Pair {
    size_t proximal, distal;
  };
  std::vector<Pair> moving_pairs_;                      // checked pairs of moving boxes
  std::vector<std::pair<size_t, size_t>> fixed_pairs_;  // checked (moving, fixed) pairs
};

}  // namespace leaf_probe
