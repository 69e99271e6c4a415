#include "leaf_probe/planning/arm_model.h"

namespace leaf_probe {

void ArmModel::boxesInBase(const JointVector& q, std::vector<Obb>& out) const {
  const std::array<Isometry, kNumFrames> T = framesInBase(q);
  const std::vector<ArmBox>& b = boxes();
  out.resize(b.size());
  for (size_t i = 0; i < b.size(); ++i) out[i] = b[i].box_in_frame.transformed(T[static_cast<size_t>(b[i].frame - 1)]);
}

bool ArmModel::inSelfCollisionNear(const JointVector& q, const JointVector& dq_segment, const MotionBound& bound,
                                   std::vector<Obb>& scratch) const {
  boxesInBase(q, scratch);
  for (size_t b = 0; b < scratch.size(); ++b) scratch[b].half_extents_m.array() += 0.5 * bound.boxMotion(b, dq_segment);
  return inSelfCollision(scratch);
}

bool ArmModel::edgeSelfCollisionFree(const JointVector& a, const JointVector& b, int segments, const MotionBound& bound,
                                     std::vector<Obb>& scratch) const {
  const JointVector dq = (b - a) / segments;
  for (int i = 0; i <= segments; ++i) {
    if (inSelfCollisionNear(a + dq * i, dq, bound, scratch)) return false;
  }
  return true;
}

std::array<Eigen::Vector3d, kNumFrames> ArmModel::referencePoints(const JointVector& q) const {
  const std::array<Isometry, kNumFrames> T = framesInBase(q);
  std::array<Eigen::Vector3d, kNumFrames> out;
  for (int i = 0; i < kNumFrames; ++i) out[static_cast<size_t>(i)] = T[static_cast<size_t>(i)].translation();
  return out;
}

double referenceDistance(const std::array<Eigen::Vector3d, kNumFrames>& a,
                         const std::array<Eigen::Vector3d, kNumFrames>& b) {
  double sum = 0.0;
  for (int i = 0; i < kNumFrames; ++i) sum += (a[static_cast<size_t>(i)] - b[static_cast<size_t>(i)]).norm();
  return sum;
}

namespace {
/// Distance from point p to the line through o along the unit vector u.
double lineDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& o, const Eigen::Vector3d& u) {
  return (p - o - (p - o).dot(u) * u).norm();
}

/// Frame i (0 = base_link) of the arm at q.
Isometry frameAt(const std::array<Isometry, kNumFrames>& T, int i) {
  return i == 0 ? Isometry::Identity() : T[static_cast<size_t>(i - 1)];
}
}  // namespace

MotionBound::MotionBound(const ArmModel& arm, bool dh_bound) {
  // Joint j turns every point p of a box about its axis (through o_{j-1} along z_{j-1}), so p's speed is at most
  // sum_j |dq_j| * dist(p, axis_j), and radius(box, j) must bound dist(p, axis_j) over all configurations.
  // Two bounds, the smaller is kept:
  // - chain: |p - o_{j-1}| <= the link lengths |o_k - o_{k-1}| from o_{j-1} to the box's frame origin plus the
  //   box's reach from that origin (link lengths are configuration independent in DH);
  // - DH: in the box's frame f, o_{f-1} and z_{f-1} are constant (frame f is frame f-1 turned about z_{f-1}, then
  //   moved by d_f along it and a_f along the new x), so dist(p, axis_f) is exact at the box's corners (a convex
  //   function's maximum over a box), and for j < f dist(p, axis_j) <= dist(o_{f-1}, axis_j) + |p - o_{f-1}| with
  //   dist(o_{f-1}, axis_j) <= |a_j| + the link lengths from o_j to o_{f-1} (|a_j| = dist(o_j, axis_j)).
  // The DH quantities are taken at the zero configuration and used only where they hold at test configurations
  // too (an arm that is not in DH form keeps the chain bound). A safety factor covers round-off.
  constexpr double kSafety = 1.0 + 1e-6;
  constexpr double kConstancyTolM = 1e-9;
  const JointVector zero = JointVector::Zero();
  const std::array<Isometry, kNumFrames> T0 = arm.framesInBase(zero);
  std::array<double, kNumFrames + 1> link{};    // link[k] = |o_k - o_{k-1}|
  std::array<double, kNumFrames + 1> offset{};  // offset[j] = dist(o_j, axis_j)
  for (int k = 1; k <= kNumFrames; ++k) {
    const Isometry prev = frameAt(T0, k - 1), cur = frameAt(T0, k);
    link[static_cast<size_t>(k)] = (cur.translation() - prev.translation()).norm();
    offset[static_cast<size_t>(k)] =
        lineDistance(cur.translation(), prev.translation(), prev.linear().col(2).normalized());
  }
  // Test configurations for the DH constancy (deterministic, spread over several turns of every joint).
  std::vector<JointVector> tests;
  for (int t = 1; t <= 6; ++t) {
    JointVector q;
    for (int j = 0; j < kNumJoints; ++j) q[j] = std::sin(1.7 * t + 0.9 * j) * 3.0;
    tests.push_back(q);
  }
  std::vector<std::array<Isometry, kNumFrames>> test_frames;
  for (const JointVector& q : tests) test_frames.push_back(arm.framesInBase(q));
  auto dhHolds = [&](int f) {
    // o_{f-1}, z_{f-1} in frame f, and dist(o_k, axis_k) for k < f, as at the zero configuration.
    const Isometry inv0 = frameAt(T0, f).inverse();
    const Eigen::Vector3d o0 = inv0 * frameAt(T0, f - 1).translation();
    const Eigen::Vector3d z0 = inv0.linear() * frameAt(T0, f - 1).linear().col(2);
    for (const auto& T : test_frames) {
      const Isometry inv = frameAt(T, f).inverse();
      if ((inv * frameAt(T, f - 1).translation() - o0).norm() > kConstancyTolM) return false;
      if ((inv.linear() * frameAt(T, f - 1).linear().col(2) - z0).norm() > kConstancyTolM) return false;
      for (int k = 1; k < f; ++k) {
        const double d = lineDistance(frameAt(T, k).translation(), frameAt(T, k - 1).translation(),
                                      frameAt(T, k - 1).linear().col(2).normalized());
        if (std::abs(d - offset[static_cast<size_t>(k)]) > kConstancyTolM) return false;
        const double l = (frameAt(T, k).translation() - frameAt(T, k - 1).translation()).norm();
        if (std::abs(l - link[static_cast<size_t>(k)]) > kConstancyTolM) return false;
      }
    }
    return true;
  };
  for (const ArmBox& box : arm.boxes()) {
    const int f = box.frame;
    JointVector r = JointVector::Zero();
    const double box_reach = box.box_in_frame.center.norm() + box.box_in_frame.half_extents_m.norm();
    for (int j = 1; j <= f; ++j) {
      double chain = 0.0;
      for (int k = j; k <= f; ++k) chain += link[static_cast<size_t>(k)];
      r[j - 1] = chain + box_reach;
    }
    if (dh_bound && dhHolds(f)) {
      const Isometry inv0 = frameAt(T0, f).inverse();
      const Eigen::Vector3d o = inv0 * frameAt(T0, f - 1).translation();
      const Eigen::Vector3d z = (inv0.linear() * frameAt(T0, f - 1).linear().col(2)).normalized();
      double axis_f = 0.0, from_o = 0.0;
      const Obb& b = box.box_in_frame;
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d s((c & 1) ? 1.0 : -1.0, (c & 2) ? 1.0 : -1.0, (c & 4) ? 1.0 : -1.0);
        const Eigen::Vector3d corner = b.center + b.axes * s.cwiseProduct(b.half_extents_m);
        axis_f = std::max(axis_f, lineDistance(corner, o, z));
        from_o = std::max(from_o, (corner - o).norm());
      }
      r[f - 1] = std::min(r[f - 1], axis_f);
      for (int j = 1; j < f; ++j) {
        double to_origin = offset[static_cast<size_t>(j)];
        for (int k = j + 1; k <= f - 1; ++k) to_origin += link[static_cast<size_t>(k)];
        r[j - 1] = std::min(r[j - 1], to_origin + from_o);
      }
    }
    radius_.push_back(r * kSafety);
  }
}

double MotionBound::maxMotion(const JointVector& dq) const {
  double m = 0.0;
  for (size_t b = 0; b < radius_.size(); ++b) m = std::max(m, boxMotion(b, dq));
  return m;
}

}  // namespace leaf_probe
