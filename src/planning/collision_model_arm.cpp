#include "leaf_probe/planning/collision_model_arm.h"

#include <algorithm>
#include <fstream>
#include <sstream>

namespace leaf_probe {

CollisionModelArm::CollisionModelArm(CollisionModel model, const std::string& urdf_text, const JointLimits& limits)
    : model_(std::move(model)), limits_(limits) {
  // CollisionModel's moving boxes all ride on DH frames 1..6; their order is kept so that boxes placed by
  // boxesInBase() can be handed back to CollisionModel::inSelfCollision(boxes).
  for (const LinkBox& b : model_.movingBoxes()) {
    boxes_.push_back(ArmBox{std::clamp(b.frame, 1, kNumFrames), b.box_in_frame});
  }
  const size_t m = boxes_.size();
  for (size_t i = 0; i < m; ++i) {
    for (size_t j = i + 1; j < m; ++j) {
      if (model_.isAllowedPair(i, j) || boxes_[i].frame == boxes_[j].frame) continue;
      moving_pairs_.push_back(boxes_[i].frame < boxes_[j].frame ? Pair{i, j} : Pair{j, i});
    }
    for (size_t k = 0; k < model_.fixedBoxes().size(); ++k) {
      if (!model_.isAllowedPair(i, m + k)) fixed_pairs_.emplace_back(i, k);
    }
  }
  std::ostringstream id;
  id.precision(17);
  id << urdf_text << "\nlimits";
  for (int j = 0; j < kNumJoints; ++j) id << ' ' << limits_.lower[j] << ' ' << limits_.upper[j];
  identity_ = base_identity_ = id.str();
}

Result<std::unique_ptr<CollisionModelArm>> CollisionModelArm::fromRobotConfigFile(const std::string& robot_yaml,
                                                                                  RobotConfig* config_out) {
  Result<RobotConfig> config = loadRobotConfigFile(robot_yaml);
  if (!config) return Error{config.error()};
  std::ifstream in(config->urdf_path);
  if (!in) return Error{robot_yaml + ": cannot open URDF " + config->urdf_path};
  std::stringstream text;
  text << in.rdbuf();
  Result<CollisionModel> model = CollisionModel::fromUrdfString(text.str());
  if (!model) return Error{config->urdf_path + ": " + model.error()};
  if (config_out) *config_out = *config;
  return std::make_unique<CollisionModelArm>(std::move(model).value(), text.str(), config->limits);
}

namespace {
bool spheresApart(const Obb& a, const Obb& b) {
  const double r = a.half_extents_m.norm() + b.half_extents_m.norm();
  return (a.center - b.center).squaredNorm() > r * r;
}

/// Distance from a point to a box (0 inside).
double pointBoxDistance(const Eigen::Vector3d& p, const Obb& box) {
  const Eigen::Vector3d local = box.axes.transpose() * (p - box.center);
  return (local.cwiseAbs() - box.half_extents_m).cwiseMax(0.0).norm();
}

/// A lower bound on the distance between two boxes (<= 0: they may touch): each box lies inside the sphere about
/// its centre through its corners, so the distance is at least (centre of one to the other box) - its radius, the
/// larger of the two ways round. Never looser than the gap between the two spheres, and much tighter when one box
/// is long or flat (links, walls, the mobile base).
double gapLowerBound(const Obb& a, const Obb& b) {
  return std::max(pointBoxDistance(a.center, b) - a.half_extents_m.norm(),
                  pointBoxDistance(b.center, a) - b.half_extents_m.norm());
}
}  // namespace

void CollisionModelArm::setSelfClearance(double clearance_m) {
  self_clearance_m_ = std::max(0.0, clearance_m);
  updateIdentity();
}

void CollisionModelArm::setFixedClearance(double clearance_m) {
  fixed_clearance_m_ = std::max(0.0, clearance_m);
  fixed_clearance_set_ = true;
  updateIdentity();
}

void CollisionModelArm::updateIdentity() {
  std::ostringstream id;
  id.precision(17);
  id << base_identity_;
  if (self_clearance_m_ > 0.0) id << "\nself_clearance " << self_clearance_m_;
  if (fixed_clearance_set_) id << "\nfixed_clearance " << fixed_clearance_m_;
  identity_ = id.str();
}

bool CollisionModelArm::inSelfCollision(const JointVector& q) const {
  if (self_clearance_m_ <= 0.0 && fixedClearance() <= 0.0) return model_.inSelfCollision(q);
  if (!q.allFinite()) return true;
  thread_local std::vector<Obb> boxes;
  boxesInBase(q, boxes);
  return inSelfCollision(boxes);
}

bool CollisionModelArm::inSelfCollision(const std::vector<Obb>& moving_in_base) const {
  if (moving_in_base.size() != boxes_.size()) return true;  // not boxes of this model: be conservative
  for (const Pair& p : moving_pairs_) {
    const Obb& a = moving_in_base[p.proximal];
    Obb b = moving_in_base[p.distal];
    b.half_extents_m.array() += self_clearance_m_;
    if (!spheresApart(a, b) && intersects(a, b)) return true;
  }
  for (const auto& [i, k] : fixed_pairs_) {
    const Obb& f = model_.fixedBoxes()[k];
    Obb m = moving_in_base[i];
    m.half_extents_m.array() += fixedClearance();
    if (!spheresApart(m, f) && intersects(m, f)) return true;
  }
  return false;
}

bool CollisionModelArm::inSelfCollisionNear(const JointVector& q, const JointVector& dq_segment,
                                            const MotionBound& bound, std::vector<Obb>& scratch) const {
  boxesInBase(q, scratch);
  for (const Pair& p : moving_pairs_) {
    Obb distal = scratch[p.distal];
    distal.half_extents_m.array() +=
        0.5 * bound.boxMotion(p.distal, dq_segment, boxes_[p.proximal].frame + 1, boxes_[p.distal].frame) +
        self_clearance_m_;
    const Obb& a = scratch[p.proximal];
    if (!spheresApart(a, distal) && intersects(a, distal)) return true;
  }
  for (const auto& [i, k] : fixed_pairs_) {
    Obb grown = scratch[i];
    grown.half_extents_m.array() += 0.5 * bound.boxMotion(i, dq_segment) + fixedClearance();
    const Obb& f = model_.fixedBoxes()[k];
    if (!spheresApart(grown, f) && intersects(grown, f)) return true;
  }
  return false;
}

bool CollisionModelArm::edgeSelfCollisionFree(const JointVector& a, const JointVector& b, int segments,
                                              const MotionBound& bound, std::vector<Obb>& scratch) const {
  const JointVector dq = (b - a) / segments;
  const size_t np = moving_pairs_.size(), nf = fixed_pairs_.size();
  // Per-thread buffers: no allocation per edge once warm (the roadmap build calls this from several threads).
  struct Span {
    int lo, hi;
    uint32_t first, count;  ///< the pairs still live in this span: live[first .. first + count)
  };
  thread_local std::vector<double> step;
  thread_local std::vector<uint32_t> live;
  thread_local std::vector<Span> queue;
  step.resize(np + nf);
  for (size_t p = 0; p < np; ++p) {
    const Pair& pr = moving_pairs_[p];
    step[p] = bound.boxMotion(pr.distal, dq, boxes_[pr.proximal].frame + 1, boxes_[pr.distal].frame);
  }
  for (size_t f = 0; f < nf; ++f) step[np + f] = bound.boxMotion(fixed_pairs_[f].first, dq);
  live.resize(np + nf);
  for (size_t p = 0; p < np + nf; ++p) live[p] = static_cast<uint32_t>(p);
  queue.clear();
  queue.push_back({0, segments, 0, static_cast<uint32_t>(np + nf)});
  // Pair p's tested box and the other one at the placed sample.
  auto boxes = [&](size_t p) -> std::pair<const Obb&, const Obb&> {
    if (p < np) return {scratch[moving_pairs_[p].distal], scratch[moving_pairs_[p].proximal]};
    return {scratch[fixed_pairs_[p - np].first], model_.fixedBoxes()[fixed_pairs_[p - np].second]};
  };
  // True if the tested box grown by `grow` misses the other one.
  auto apart = [this, np](size_t p, const Obb& tested, const Obb& other, double grow) {
    Obb grown = tested;
    grown.half_extents_m.array() += grow + (p < np ? self_clearance_m_ : fixedClearance());
    return gapLowerBound(grown, other) > 0.0 || !intersects(grown, other);
  };
  for (size_t head = 0; head < queue.size(); ++head) {
    const Span span = queue[head];
    const int c = span.lo + (span.hi - span.lo) / 2;
    boxesInBase(a + dq * c, scratch);
    // Samples lo..hi lie within max(c - lo, hi - c) steps of c; each is tested grown by half a step.
    const double reach = std::max(c - span.lo, span.hi - c) + 0.5;
    const uint32_t first_out = static_cast<uint32_t>(live.size());
    for (uint32_t k = span.first; k < span.first + span.count; ++k) {
      const uint32_t p = live[k];
      const auto [tested, other] = boxes(p);
      if (apart(p, tested, other, step[p] * reach)) continue;                           // clear for the whole span
      if (span.lo == span.hi || !apart(p, tested, other, 0.5 * step[p])) return false;  // the per-sample test at c
      live.push_back(p);
    }
    const uint32_t count = static_cast<uint32_t>(live.size()) - first_out;
    if (count == 0) continue;
    if (c > span.lo) queue.push_back({span.lo, c - 1, first_out, count});
    if (c < span.hi) queue.push_back({c + 1, span.hi, first_out, count});
  }
  return true;
}

bool CollisionModelArm::edgeSelfCollisionFreeSkipping(const JointVector& a, const JointVector& b, int segments,
                                                      const MotionBound& bound, std::vector<Obb>& scratch) const {
  const JointVector dq = (b - a) / segments;
  const size_t np = moving_pairs_.size(), nf = fixed_pairs_.size();
  // Per pair: motion of the tested box per step (relative to the other box) and the next sample to test.
  std::vector<double> step(np + nf);
  std::vector<int> next(np + nf, 0);
  for (size_t p = 0; p < np; ++p) {
    const Pair& pr = moving_pairs_[p];
    step[p] = bound.boxMotion(pr.distal, dq, boxes_[pr.proximal].frame + 1, boxes_[pr.distal].frame);
  }
  for (size_t f = 0; f < nf; ++f) step[np + f] = bound.boxMotion(fixed_pairs_[f].first, dq);
  // Tests one pair at sample i; returns false on collision, else schedules its next test.
  auto test = [&](size_t p, int i, Obb grown, const Obb& other) {
    grown.half_extents_m.array() += 0.5 * step[p] + (p < np ? self_clearance_m_ : fixedClearance());
    const double gap = gapLowerBound(grown, other);
    if (gap > 0.0) {
      next[p] = i + std::max(1, step[p] > 0.0 ? static_cast<int>(std::min(gap / step[p], 1e6)) : segments + 1);
      return true;
    }
    if (intersects(grown, other)) return false;
    next[p] = i + 1;
    return true;
  };
  for (int i = 0; i <= segments; ++i) {
    bool placed = false;
    for (size_t p = 0; p < np + nf; ++p) {
      if (next[p] > i) continue;
      if (!placed) {
        boxesInBase(a + dq * i, scratch);
        placed = true;
      }
      const bool ok =
          p < np ? test(p, i, scratch[moving_pairs_[p].distal], scratch[moving_pairs_[p].proximal])
                 : test(p, i, scratch[fixed_pairs_[p - np].first], model_.fixedBoxes()[fixed_pairs_[p - np].second]);
      if (!ok) return false;
    }
  }
  return true;
}

std::array<Isometry, kNumFrames> CollisionModelArm::framesInBase(const JointVector& q) const {
  return model_.kinematics().forwardAll(q);
}

}  // namespace leaf_probe
