// The small seam between the planner and the robot model: DH frames, the moving link boxes and a self-collision
// test. CollisionModelArm adapts the URDF-based robot CollisionModel; tests may supply simpler arms. Implementations
// must be thread-safe for const use (the roadmap build calls them from several threads).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "leaf_probe/common/types.h"
#include "leaf_probe/geometry/obb.h"
#include "leaf_probe/robot/ur_kinematics.h"

namespace leaf_probe {

/// A box rigidly attached to DH frame `frame` (1..6).
struct ArmBox {
  int frame = 1;
  Obb box_in_frame;
};

class ArmModel {
 public:
  virtual ~ArmModel() = default;
  /// T_base_frame_i for the DH frames 1..6 (index 0 is frame 1). Joint i rotates about the z axis of frame i-1
  /// (frame 0 = base_link), the DH convention.
  virtual std::array<Isometry, kNumFrames> framesInBase(const JointVector& q) const = 0;
  /// Moving boxes only (the fixed chamber parts belong to inSelfCollision()).
  virtual const std::vector<ArmBox>& boxes() const = 0;
  /// Self-collision including collision with the fixed chamber parts.
  virtual bool inSelfCollision(const JointVector& q) const = 0;
  /// The same test on moving boxes already placed in base_link (boxes() order), e.g. grown to cover the motion
  /// between two samples of an edge.
  virtual bool inSelfCollision(const std::vector<Obb>& moving_in_base) const = 0;
  virtual const JointLimits& limits() const = 0;
  /// Text that identifies the geometry (the URDF); hashed into roadmap files so stale files are refused.
  virtual const std::string& identity() const = 0;
  /// The fixed parts (mobile base, chamber walls) in base_link; empty when the model has none.
  virtual const std::vector<Obb>& fixedBoxes() const {
    static const std::vector<Obb> kNone;
    return kNone;
  }
  /// Which parts collide in q, for error messages; empty when the model cannot say.
  virtual std::string describeSelfCollision(const JointVector& q) const { return ""; }

  /// Self-collision test that also covers every configuration q + s * dq_segment with |s| <= 1/2 (the stretch of an
  /// edge nearest to a sample). The default grows every box by half its absolute motion bound, which is
  /// conservative for collisions with fixed parts; implementations may use tighter relative bounds for pairs of
  /// moving boxes. `scratch` is reused between calls.
  virtual bool inSelfCollisionNear(const JointVector& q, const JointVector& dq_segment, const class MotionBound& bound,
                                   std::vector<Obb>& scratch) const;

  /// True if the straight edge a -> b, sampled at `segments` equal steps, is free of self-collision in the sense of
  /// inSelfCollisionNear() at every sample. The default tests every sample; implementations may skip samples for
  /// pairs whose separation cannot close within them.
  virtual bool edgeSelfCollisionFree(const JointVector& a, const JointVector& b, int segments,
                                     const class MotionBound& bound, std::vector<Obb>& scratch) const;

  /// Every moving box in base_link (size boxes().size()).
  void boxesInBase(const JointVector& q, std::vector<Obb>& out) const;
  /// Origins of the DH frames 1..6: the paper's reference points.
  std::array<Eigen::Vector3d, kNumFrames> referencePoints(const JointVector& q) const;
};

/// Summed displacement of the reference points between two configurations (paper's edge weight and A* heuristic).
double referenceDistance(const std::array<Eigen::Vector3d, kNumFrames>& a,
                         const std::array<Eigen::Vector3d, kNumFrames>& b);

/// Upper bounds on how far any point of a box can travel when the joints move along a straight joint-space
/// segment: arc <= sum_j |dq_j| * radius(box, j), with radius(box, j) bounding the distance of every box point
/// from the axis of joint j over all configurations (DH link lengths are constant).
class MotionBound {
 public:
  /// `dh_bound` false = the chain bound alone (the previous, looser bound: reference for bench_planner --compare).
  explicit MotionBound(const ArmModel& arm, bool dh_bound = true);
  /// Bound on the path length of any point of box `b` for the joint change `dq`.
  double boxMotion(size_t b, const JointVector& dq) const { return radius_[b].cwiseProduct(dq.cwiseAbs()).sum(); }
  /// Largest boxMotion over all boxes.
  double maxMotion(const JointVector& dq) const;
  /// Bound counting only joints first_joint..last_joint (1-based, inclusive): the motion of box `b` relative to
  /// DH frame first_joint - 1.
  double boxMotion(size_t b, const JointVector& dq, int first_joint, int last_joint) const {
    double m = 0.0;
    for (int j = std::max(1, first_joint); j <= std::min(kNumJoints, last_joint); ++j) {
      m += radius_[b][j - 1] * std::abs(dq[j - 1]);
    }
    return m;
  }
  size_t numBoxes() const { return radius_.size(); }

 private:
  std::vector<JointVector> radius_;  // per box, per joint (zero for joints after the box's frame)
};

}  // namespace leaf_probe
