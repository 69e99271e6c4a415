#include "leaf_probe/robot/collision_model.h"

#include <urdf_parser/urdf_parser.h>

#include <array>
#include <fstream>
#include <map>
#include <sstream>

namespace leaf_probe {
namespace {

const std::array<std::string, kNumJoints> kUrdfJointNames = {
    "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"};
// Allowed deviation between the URDF chain and the DH kinematics when mapping links to DH frames (metres and
// rotation-matrix elements).
constexpr double kChainTolerance = 1e-9;
// Boxes per configuration placed on the stack by inSelfCollision(q); larger models fall back to the heap.
constexpr size_t kStackBoxes = 32;

Isometry toIsometry(const urdf::Pose& pose) {
  Isometry T = Isometry::Identity();
  T.translation() << pose.position.x, pose.position.y, pose.position.z;
  T.linear() = Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return T;
}

int jointIndex(const std::string& name) {
  for (int i = 0; i < kNumJoints; ++i) {
    if (kUrdfJointNames[i] == name) return i;
  }
  return -1;
}

/// T_root_link of the URDF chain for joint values q (joints outside the arm are fixed).
Isometry urdfChain(const urdf::ModelInterface& model, const std::string& link_name, const JointVector& q) {
  Isometry T = Isometry::Identity();
  urdf::LinkConstSharedPtr link = model.getLink(link_name);
  while (link && link->parent_joint) {
    const urdf::JointConstSharedPtr& joint = link->parent_joint;
    Isometry motion = Isometry::Identity();
    const int index = jointIndex(joint->name);
    if (index >= 0) {
      const Eigen::Vector3d axis(joint->axis.x, joint->axis.y, joint->axis.z);
      motion.linear() = Eigen::AngleAxisd(q[index], axis.normalized()).toRotationMatrix();
    }
    T = toIsometry(joint->parent_to_joint_origin_transform) * motion * T;
    link = model.getLink(joint->parent_link_name);
  }
  return T;
}

double poseDifference(const Isometry& a, const Isometry& b) {
  return std::max((a.translation() - b.translation()).cwiseAbs().maxCoeff(),
                  (a.linear() - b.linear()).cwiseAbs().maxCoeff());
}

/// Cheap rejection before the separating-axis test.
bool spheresOverlap(const Obb& a, double radius_a, const Obb& b, double radius_b) {
  const double r = radius_a + radius_b;
  return (a.center - b.center).squaredNorm() <= r * r;
}

/// Half extents of the axis-aligned box around an OBB.
Eigen::Vector3d aabbHalfExtents(const Obb& b) { return b.axes.cwiseAbs() * b.half_extents_m; }

bool aabbsOverlap(const Eigen::Vector3d& center_a, const Eigen::Vector3d& half_a, const Eigen::Vector3d& center_b,
                  const Eigen::Vector3d& half_b) {
  return ((center_a - center_b).cwiseAbs().array() <= (half_a + half_b).array()).all();
}

// The six arm joints of the URDF, each revolute with limits (lower <= upper, a positive velocity); every other
// joint must be fixed.
Result<std::array<urdf::JointConstSharedPtr, kNumJoints>> armJoints(const urdf::ModelInterface& model) {
  std::array<urdf::JointConstSharedPtr, kNumJoints> joints;
  for (int i = 0; i < kNumJoints; ++i) {
    urdf::JointConstSharedPtr joint = model.getJoint(kUrdfJointNames[i]);
    if (!joint) return Error{"URDF joint '" + kUrdfJointNames[i] + "' is missing"};
    if (joint->type != urdf::Joint::REVOLUTE) return Error{"URDF joint '" + kUrdfJointNames[i] + "' must be revolute"};
    if (!joint->limits) return Error{"URDF joint '" + kUrdfJointNames[i] + "' has no <limit>"};
    if (!(joint->limits->lower <= joint->limits->upper) || !(joint->limits->velocity > 0.0)) {
      return Error{"URDF joint '" + kUrdfJointNames[i] + "' needs lower <= upper and a positive velocity limit"};
    }
    joints[i] = joint;
  }
  for (const auto& [name, joint] : model.joints_) {
    if (jointIndex(name) < 0 && joint->type != urdf::Joint::FIXED) {
      return Error{"URDF joint '" + name + "' is neither an arm joint nor fixed"};
    }
  }
  return joints;
}

// Box collision geometries per link (a link with several gets numbered box names).
std::map<std::string, int> boxCountsPerLink(const urdf::ModelInterface& model) {
  std::map<std::string, int> boxes_per_link;
  for (const auto& [name, link] : model.links_) {
    for (const auto& collision : link->collision_array) {
      if (collision->geometry && collision->geometry->type == urdf::Geometry::BOX) ++boxes_per_link[name];
    }
  }
  return boxes_per_link;
}

// The DH frame a link moves with: the nearest arm joint above it (0 = fixed to base_link).
int dhFrameOf(const urdf::ModelInterface& model, const urdf::LinkConstSharedPtr& link) {
  for (urdf::LinkConstSharedPtr l = link; l && l->parent_joint; l = model.getLink(l->parent_joint->parent_link_name)) {
    const int index = jointIndex(l->parent_joint->name);
    if (index >= 0) return index + 1;
  }
  return 0;
}

// The collision boxes of link `name` in its DH frame (T_frame_link: the link in that frame); only boxes are
// supported, each with a positive size. `numbered`: the link has several, named name#0, name#1, ...
Result<std::vector<LinkBox>> boxesOfLink(const std::string& name, const urdf::Link& link, int frame,
                                         const Isometry& T_frame_link, bool numbered) {
  std::vector<LinkBox> out;
  int box_index = 0;
  for (const auto& collision : link.collision_array) {
    if (!collision->geometry) continue;
    if (collision->geometry->type != urdf::Geometry::BOX) {
      return Error{"URDF link '" + name + "' has a non-box collision geometry (only boxes are supported)"};
    }
    const auto& box = static_cast<const urdf::Box&>(*collision->geometry);
    const Eigen::Vector3d size(box.dim.x, box.dim.y, box.dim.z);
    if (!size.allFinite() || (size.array() <= 0.0).any()) {
      return Error{"URDF link '" + name + "' has a box with a non-positive size"};
    }
    const Isometry T_frame_box = T_frame_link * toIsometry(collision->origin);
    LinkBox lb;
    lb.name = numbered ? name + "#" + std::to_string(box_index) : name;
    lb.frame = frame;
    lb.box_in_frame.center = T_frame_box.translation();
    lb.box_in_frame.axes = T_frame_box.linear();
    lb.box_in_frame.half_extents_m = 0.5 * size;
    ++box_index;
    out.push_back(lb);
  }
  return out;
}

}  // namespace

Result<CollisionModel> CollisionModel::fromUrdfFile(const std::string& urdf_path) {
  std::ifstream in(urdf_path);
  if (!in) return Error{"cannot read URDF file '" + urdf_path + "'"};
  std::stringstream text;
  text << in.rdbuf();
  Result<CollisionModel> model = fromUrdfString(text.str());
  if (!model) return Error{urdf_path + ": " + model.error()};
  return model;
}

Result<CollisionModel> CollisionModel::fromUrdfString(const std::string& urdf_xml) {
  urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(urdf_xml);
  if (!model) return Error{"URDF could not be parsed"};
  return fromModel(*model);
}

Result<CollisionModel> CollisionModel::fromModel(const urdf::ModelInterface& model) {
  CollisionModel out;
  urdf::LinkConstSharedPtr root = model.getRoot();
  if (!root || root->name != "base_link") return Error{"the URDF root link must be 'base_link'"};

  // Arm joints: limits, speeds and the links they join.
  auto joints = armJoints(model);
  if (!joints) return joints.failure();
  for (int i = 0; i < kNumJoints; ++i) {
    const urdf::Joint& joint = *(*joints)[i];
    out.limits_.lower[i] = joint.limits->lower;
    out.limits_.upper[i] = joint.limits->upper;
    out.max_velocity_rad_s_[i] = joint.limits->velocity;
    out.joint_parent_link_[i] = joint.parent_link_name;
    out.joint_child_link_[i] = joint.child_link_name;
  }

  // Two configurations: the link-to-DH-frame offset must be the same in both, or the URDF chain is not the DH arm.
  JointVector q_zero = JointVector::Zero();
  JointVector q_probe;
  q_probe << 0.3, -1.1, 1.7, -0.6, 2.2, -2.9;
  const auto frames_zero = out.kinematics_.forwardAll(q_zero);
  const auto frames_probe = out.kinematics_.forwardAll(q_probe);
  const Isometry identity = Isometry::Identity();

  std::vector<BoxMeta> moving_meta;
  std::vector<BoxMeta> fixed_meta;
  std::map<std::string, int> boxes_per_link = boxCountsPerLink(model);
  for (const auto& [name, link] : model.links_) {
    const int frame = dhFrameOf(model, link);
    const Isometry& F_zero = frame == 0 ? identity : frames_zero[frame - 1];
    const Isometry& F_probe = frame == 0 ? identity : frames_probe[frame - 1];
    const Isometry T_frame_link = F_zero.inverse() * urdfChain(model, name, q_zero);
    const Isometry T_frame_link_probe = F_probe.inverse() * urdfChain(model, name, q_probe);
    if (poseDifference(T_frame_link, T_frame_link_probe) > kChainTolerance) {
      return Error{"URDF link '" + name + "' does not move rigidly with DH frame " + std::to_string(frame) +
                   ": the joint chain does not match the UR10 DH parameters"};
    }
    auto boxes = boxesOfLink(name, *link, frame, T_frame_link, boxes_per_link[name] > 1);
    if (!boxes) return boxes.failure();
    for (const LinkBox& lb : *boxes) {
      (frame == 0 ? out.fixed_ : out.moving_).push_back(lb);
      (frame == 0 ? fixed_meta : moving_meta).push_back(BoxMeta{name, frame});
    }
  }
  if (out.moving_.empty()) return Error{"the URDF has no box collision geometry on the arm"};

  out.meta_ = moving_meta;
  out.meta_.insert(out.meta_.end(), fixed_meta.begin(), fixed_meta.end());
  for (const LinkBox& b : out.moving_) out.bounding_radius_m_.push_back(b.box_in_frame.half_extents_m.norm());
  for (const LinkBox& b : out.fixed_) {
    out.bounding_radius_m_.push_back(b.box_in_frame.half_extents_m.norm());
    out.fixed_in_base_.push_back(b.box_in_frame);
    out.fixed_aabb_half_m_.push_back(aabbHalfExtents(b.box_in_frame));
  }
  const int num_moving = static_cast<int>(out.moving_.size());
  const int num_fixed = static_cast<int>(out.fixed_.size());
  for (int i = 0; i < num_moving; ++i) {
    for (int j = i + 1; j < num_moving; ++j) {
      if (!out.isAllowedPair(i, j)) out.moving_pairs_.emplace_back(i, j);
    }
    for (int k = 0; k < num_fixed; ++k) {
      if (!out.isAllowedPair(i, num_moving + k)) out.fixed_pairs_.emplace_back(i, k);
    }
  }
  return out;
}

bool CollisionModel::isAllowedPair(size_t i, size_t j) const {
  if (i >= meta_.size() || j >= meta_.size() || i == j) return true;
  const BoxMeta* a = &meta_[i];
  const BoxMeta* b = &meta_[j];
  if (a->frame == b->frame) return true;  // one rigid body (e.g. the sensing unit on wrist 3, or two fixed parts)
  if (a->frame > b->frame) std::swap(a, b);
  // Links joined directly by arm joint b->frame touch by construction.
  return b->frame == a->frame + 1 && b->link == joint_child_link_[b->frame - 1] &&
         a->link == joint_parent_link_[b->frame - 1];
}

void CollisionModel::movingBoxesInBase(const JointVector& q, std::vector<Obb>& out) const {
  const auto frames = kinematics_.forwardAll(q);
  out.resize(moving_.size());
  for (size_t i = 0; i < moving_.size(); ++i)
    out[i] = moving_[i].box_in_frame.transformed(frames[moving_[i].frame - 1]);
}

const std::vector<Obb>& CollisionModel::fixedBoxes() const { return fixed_in_base_; }
const std::vector<LinkBox>& CollisionModel::movingBoxes() const { return moving_; }
const UrKinematics& CollisionModel::kinematics() const { return kinematics_; }
const JointLimits& CollisionModel::limits() const { return limits_; }

bool CollisionModel::anyCollision(const Obb* boxes) const {
  for (const auto& [i, j] : moving_pairs_) {
    if (spheresOverlap(boxes[i], bounding_radius_m_[i], boxes[j], bounding_radius_m_[j]) &&
        intersects(boxes[i], boxes[j])) {
      return true;
    }
  }
  // The fixed parts are large (walls, floor): an AABB test rejects far better than a bounding sphere.
  std::array<Eigen::Vector3d, kStackBoxes> stack_half;
  std::vector<Eigen::Vector3d> heap_half;
  Eigen::Vector3d* half = stack_half.data();
  if (moving_.size() > kStackBoxes) {
    heap_half.resize(moving_.size());
    half = heap_half.data();
  }
  for (size_t i = 0; i < moving_.size(); ++i) half[i] = aabbHalfExtents(boxes[i]);
  for (const auto& [i, k] : fixed_pairs_) {
    if (aabbsOverlap(boxes[i].center, half[i], fixed_in_base_[k].center, fixed_aabb_half_m_[k]) &&
        intersects(boxes[i], fixed_in_base_[k])) {
      return true;
    }
  }
  return false;
}

bool CollisionModel::inSelfCollision(const std::vector<Obb>& moving_in_base) const {
  if (moving_in_base.size() != moving_.size()) return true;  // not boxes of this model: be conservative
  return anyCollision(moving_in_base.data());
}

bool CollisionModel::inSelfCollision(const JointVector& q) const {
  if (!q.allFinite()) return true;  // no configuration: never report it as free
  const auto frames = kinematics_.forwardAll(q);
  std::array<Obb, kStackBoxes> stack_boxes;
  std::vector<Obb> heap_boxes;
  Obb* boxes = stack_boxes.data();
  if (moving_.size() > kStackBoxes) {
    heap_boxes.resize(moving_.size());
    boxes = heap_boxes.data();
  }
  for (size_t i = 0; i < moving_.size(); ++i)
    boxes[i] = moving_[i].box_in_frame.transformed(frames[moving_[i].frame - 1]);
  return anyCollision(boxes);
}

std::optional<std::pair<std::string, std::string>> CollisionModel::firstCollision(const JointVector& q) const {
  if (!q.allFinite()) return std::make_pair(std::string("<non-finite configuration>"), std::string());
  std::vector<Obb> boxes;
  movingBoxesInBase(q, boxes);
  for (const auto& [i, j] : moving_pairs_) {
    if (intersects(boxes[i], boxes[j])) return std::make_pair(moving_[i].name, moving_[j].name);
  }
  for (const auto& [i, k] : fixed_pairs_) {
    if (intersects(boxes[i], fixed_in_base_[k])) return std::make_pair(moving_[i].name, fixed_[k].name);
  }
  return std::nullopt;
}

}  // namespace leaf_probe
