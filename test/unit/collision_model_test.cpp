#include "leaf_probe/robot/collision_model.h"
#include "leaf_probe/common/package_paths.h"

#include <gtest/gtest.h>

#include <fstream>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <random>
#include <set>
#include <sstream>

#include "leaf_probe/robot/robot_config.h"

namespace leaf_probe {
namespace {

const std::string kUrdfPath = packageDir() + "/config/urdf/ur10_leaf_probe.urdf";
const std::string kRobotYaml = packageDir() + "/config/robot.yaml";

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class CollisionModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto loaded = CollisionModel::fromUrdfFile(kUrdfPath);
    ASSERT_TRUE(loaded.ok()) << loaded.error();
    model_ = std::make_unique<CollisionModel>(std::move(loaded).value());
  }
  std::unique_ptr<CollisionModel> model_;
};

TEST_F(CollisionModelTest, OneBoxPerLinkOnTheRightFrames) {
  std::map<std::string, int> frames;
  for (const LinkBox& b : model_->movingBoxes()) frames[b.name] = b.frame;
  const std::map<std::string, int> expected = {{"shoulder_link", 1},
                                               {"upper_arm_link", 2},
                                               {"forearm_link", 3},
                                               {"wrist_1_link", 4},
                                               {"wrist_2_link", 5},
                                               {"wrist_3_link", 6},
                                               {"kinect2_ir_optical_frame", 6},
                                               {"profilometer_optical_frame", 6},
                                               {"probe_tip", 6}};
  EXPECT_EQ(frames, expected);
  std::set<std::string> fixed;
  for (const LinkBox& b : model_->fixedLinkBoxes()) fixed.insert(b.name);
  EXPECT_EQ(fixed, (std::set<std::string>{"base_link", "mobile_base", "chamber_floor", "chamber_back_wall",
                                          "chamber_left_wall", "chamber_right_wall"}));
  EXPECT_EQ(model_->fixedBoxes().size(), fixed.size());
  EXPECT_DOUBLE_EQ(model_->maxVelocity()[0], 2.094);
  EXPECT_DOUBLE_EQ(model_->maxVelocity()[5], 3.142);
  EXPECT_NEAR(model_->limits().upper[2], 2.0 * M_PI, 1e-12);
}

TEST_F(CollisionModelTest, BoxesInBaseFollowTheUrdfChain) {
  // Every moving box placed by the model must equal the URDF box placed by KDL's own chain evaluation.
  KDL::Tree tree;
  ASSERT_TRUE(kdl_parser::treeFromFile(kUrdfPath, tree));
  std::map<std::string, Eigen::Vector3d> center_in_link_at_first_q;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-M_PI, M_PI);
  for (int n = 0; n < 50; ++n) {
    JointVector q;
    for (int j = 0; j < kNumJoints; ++j) q[j] = u(rng);
    std::vector<Obb> boxes;
    model_->movingBoxesInBase(q, boxes);
    ASSERT_EQ(boxes.size(), model_->movingBoxes().size());
    for (size_t i = 0; i < boxes.size(); ++i) {
      const std::string& link = model_->movingBoxes()[i].name;
      KDL::Chain chain;
      ASSERT_TRUE(tree.getChain("base_link", link, chain)) << link;
      KDL::ChainFkSolverPos_recursive solver(chain);
      KDL::JntArray joints(chain.getNrOfJoints());
      for (unsigned j = 0; j < chain.getNrOfJoints(); ++j) joints(j) = q[j];
      KDL::Frame f;
      solver.JntToCart(joints, f);
      // Box centre in the link frame, as a homogeneous check: the box centre expressed back in the link frame
      // must be the (constant) URDF collision origin, whatever q is.
      const Eigen::Vector3d p(f.p.x(), f.p.y(), f.p.z());
      Eigen::Matrix3d R;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) R(r, c) = f.M(r, c);
      }
      const Eigen::Vector3d center_in_link = R.transpose() * (boxes[i].center - p);
      auto [it, inserted] = center_in_link_at_first_q.emplace(link, center_in_link);
      if (!inserted) {
        EXPECT_LT((it->second - center_in_link).norm(), 1e-9) << link;
      }
    }
  }
  // And at q = 0 the probe stick's centre is 0.13 m behind the tip along the flange z.
  std::vector<Obb> boxes;
  model_->movingBoxesInBase(JointVector::Zero(), boxes);
  const Isometry T_base_flange = model_->kinematics().forward(JointVector::Zero());
  for (size_t i = 0; i < boxes.size(); ++i) {
    if (model_->movingBoxes()[i].name != "probe_tip") continue;
    const Eigen::Vector3d expected = T_base_flange * Eigen::Vector3d(0.0866, 0.0268, 0.2485 - 0.13);
    EXPECT_LT((boxes[i].center - expected).norm(), 1e-12);
  }
}

TEST_F(CollisionModelTest, HomeIsFreeAndObviousCollisionsAreFound) {
  auto config = loadRobotConfigFile(kRobotYaml);
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_FALSE(model_->inSelfCollision(config->home_rad));
  EXPECT_FALSE(model_->firstCollision(config->home_rad).has_value());

  // Stretched arm pointing up into the chamber at 45 deg, tool along the arm: free (the flange ends above the
  // back wall's inner face).
  JointVector stretched;
  stretched << M_PI, -M_PI / 4, 0.0, -3 * M_PI / 4, -M_PI / 2, 0.0;
  EXPECT_FALSE(model_->inSelfCollision(stretched)) << model_->firstCollision(stretched)->first;
  // The same arm horizontal at shoulder height: the probe reaches through the back wall (x = 1.35 m).
  stretched[1] = 0.0;
  stretched[3] = -M_PI;
  auto wall = model_->firstCollision(stretched);
  ASSERT_TRUE(wall.has_value());
  EXPECT_EQ(wall->second, "chamber_back_wall");

  // Shoulder lifted down by 90 deg: the upper arm and forearm go straight into the mobile base.
  JointVector down = stretched;
  down[1] = M_PI / 2;
  auto hit = model_->firstCollision(down);
  ASSERT_TRUE(hit.has_value());
  EXPECT_TRUE(model_->inSelfCollision(down));

  // Elbow folded back completely: the wrist hits the upper arm (not an adjacent pair).
  JointVector folded = config->home_rad;
  folded[2] = 3.1;
  EXPECT_TRUE(model_->inSelfCollision(folded));

  // Arm reaching down into the floor of the chamber.
  JointVector floor;
  floor << M_PI, -0.3, 1.6, -2.8, -M_PI / 2, 0.0;
  auto floor_hit = model_->firstCollision(floor);
  ASSERT_TRUE(floor_hit.has_value());
  EXPECT_TRUE(model_->inSelfCollision(floor));
}

TEST_F(CollisionModelTest, AllowedPairsAreAdjacentLinksAndRigidBodies) {
  const auto& moving = model_->movingBoxes();
  const size_t m = moving.size();
  auto index = [&](const std::string& name) -> size_t {
    for (size_t i = 0; i < m; ++i) {
      if (moving[i].name == name) return i;
    }
    for (size_t k = 0; k < model_->fixedLinkBoxes().size(); ++k) {
      if (model_->fixedLinkBoxes()[k].name == name) return m + k;
    }
    ADD_FAILURE() << name;
    return 0;
  };
  EXPECT_TRUE(model_->isAllowedPair(index("base_link"), index("shoulder_link")));
  EXPECT_TRUE(model_->isAllowedPair(index("shoulder_link"), index("upper_arm_link")));
  EXPECT_TRUE(model_->isAllowedPair(index("upper_arm_link"), index("forearm_link")));
  EXPECT_TRUE(model_->isAllowedPair(index("wrist_2_link"), index("wrist_3_link")));
  EXPECT_TRUE(model_->isAllowedPair(index("wrist_3_link"), index("probe_tip")));
  EXPECT_TRUE(model_->isAllowedPair(index("kinect2_ir_optical_frame"), index("profilometer_optical_frame")));
  EXPECT_FALSE(model_->isAllowedPair(index("wrist_2_link"), index("probe_tip")));
  EXPECT_FALSE(model_->isAllowedPair(index("forearm_link"), index("probe_tip")));
  EXPECT_FALSE(model_->isAllowedPair(index("upper_arm_link"), index("wrist_1_link")));
  EXPECT_FALSE(model_->isAllowedPair(index("mobile_base"), index("shoulder_link")));
  EXPECT_FALSE(model_->isAllowedPair(index("base_link"), index("upper_arm_link")));
}

TEST_F(CollisionModelTest, BatchCheckEqualsConfigurationCheck) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-M_PI, M_PI);
  int collisions = 0;
  for (int n = 0; n < 2000; ++n) {
    JointVector q;
    for (int j = 0; j < kNumJoints; ++j) q[j] = u(rng);
    std::vector<Obb> boxes;
    model_->movingBoxesInBase(q, boxes);
    const bool hit = model_->inSelfCollision(q);
    EXPECT_EQ(hit, model_->inSelfCollision(boxes));
    EXPECT_EQ(hit, model_->firstCollision(q).has_value());
    collisions += hit;
  }
  // Random configurations over the full circle collide often, but not always.
  EXPECT_GT(collisions, 200);
  EXPECT_LT(collisions, 1900);
}

TEST_F(CollisionModelTest, WristBoxesNeverTouchTheirSecondNeighbours) {
  // The UR10 wrist can turn freely: the boxes must not make forearm/wrist 2 or wrist 1/wrist 3 collide anywhere.
  const auto& moving = model_->movingBoxes();
  auto index = [&](const std::string& name) {
    for (size_t i = 0; i < moving.size(); ++i) {
      if (moving[i].name == name) return i;
    }
    ADD_FAILURE() << name;
    return size_t{0};
  };
  const size_t forearm = index("forearm_link");
  const size_t wrist_1 = index("wrist_1_link");
  const size_t wrist_2 = index("wrist_2_link");
  const size_t wrist_3 = index("wrist_3_link");
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-M_PI, M_PI);
  std::vector<Obb> boxes;
  for (int n = 0; n < 20000; ++n) {
    JointVector q;
    for (int j = 0; j < kNumJoints; ++j) q[j] = u(rng);
    model_->movingBoxesInBase(q, boxes);
    ASSERT_FALSE(intersects(boxes[forearm], boxes[wrist_2])) << q.transpose();
    ASSERT_FALSE(intersects(boxes[wrist_1], boxes[wrist_3])) << q.transpose();
  }
}

TEST_F(CollisionModelTest, NonFiniteConfigurationIsNeverFree) {
  JointVector q = JointVector::Zero();
  q[3] = std::nan("");
  EXPECT_TRUE(model_->inSelfCollision(q));
  EXPECT_TRUE(model_->firstCollision(q).has_value());
}

TEST(CollisionModelLoading, BadUrdfsGiveClearErrors) {
  EXPECT_FALSE(CollisionModel::fromUrdfFile("/nonexistent/robot.urdf").ok());
  EXPECT_FALSE(CollisionModel::fromUrdfString("<robot name='x'>").ok());
  const std::string urdf = readFile(kUrdfPath);

  std::string sphere = urdf;
  const std::string box = "<box size=\"0.09 0.09 0.11\"/>";
  ASSERT_NE(sphere.find(box), std::string::npos);
  for (size_t at = sphere.find(box); at != std::string::npos; at = sphere.find(box)) {
    sphere.replace(at, box.size(), "<sphere radius=\"0.05\"/>");
  }
  auto r1 = CollisionModel::fromUrdfString(sphere);
  ASSERT_FALSE(r1.ok());
  EXPECT_NE(r1.error().find("non-box"), std::string::npos) << r1.error();

  std::string wrong_chain = urdf;
  const std::string elbow = "<origin xyz=\"-0.612 0 0\" rpy=\"0 0 0\"/>";
  ASSERT_NE(wrong_chain.find(elbow), std::string::npos);
  wrong_chain.replace(wrong_chain.find(elbow), elbow.size(), "<origin xyz=\"-0.600 0 0\" rpy=\"0 0 0\"/>");
  auto r2 = CollisionModel::fromUrdfString(wrong_chain);
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.error().find("DH"), std::string::npos) << r2.error();

  std::string renamed = urdf;
  const std::string joint = "name=\"elbow_joint\"";
  renamed.replace(renamed.find(joint), joint.size(), "name=\"elbow\"");
  auto r3 = CollisionModel::fromUrdfString(renamed);
  ASSERT_FALSE(r3.ok());
  EXPECT_NE(r3.error().find("elbow_joint"), std::string::npos) << r3.error();
}

}  // namespace
}  // namespace leaf_probe
