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
  identity_ = id.str();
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

bool CollisionModelArm::inSelfCollision(const std::vector<Obb>& moving_in_base) const {
  if (moving_in_base.size() != boxes_.size()) return true;  // not boxes of this model: be conservative
  for (const Pair& p : moving_pairs_) {
    const Obb& a = moving_in_base[p.proximal];
    const Obb& b = moving_in_base[p.distal];
    if (!spheresApart(a, b) && intersects(a, b)) return true;
  }
  for (const auto& [i, k] : fixed_pairs_) {
    const Obb& f = model_.fixedBoxes()[k];
    if (!spheresApart(moving_in_base[i], f) && intersects(moving_in_base[i], f)) return true;
  }
  return false;
}

bool CollisionModelArm::inSelfCollisionNear(const JointVector& q, const JointVector& dq_segment,
                                            const MotionBound& bound, std::vector<Obb>& scratch) const {
  boxesInBase(q, scratch);
  for (const Pair& p : moving_pairs_) {
    Obb distal = scratch[p.distal];
    distal.half_extents_m.array() +=
        0.5 * bound.boxMotion(p.distal, dq_segment, boxes_[p.proximal].frame + 1, boxes_[p.distal].frame);
    const Obb& a = scratch[p.proximal];
    if (!spheresApart(a, distal) && intersects(a, distal)) return true;
  }
  for (const auto& [i, k] : fixed_pairs_) {
    Obb grown = scratch[i];
    grown.half_extents_m.array() += 0.5 * bound.boxMotion(i, dq_segment);
    const Obb& f = model_.fixedBoxes()[k];
    if (!spheresApart(grown, f) && intersects(grown, f)) return true;
  }
  return false;
}

bool CollisionModelArm::edgeSelfCollisionFree(const JointVector& a, const JointVector& b, int segments,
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
    grown.half_extents_m.array() += 0.5 * step[p];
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
