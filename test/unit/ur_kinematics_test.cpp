#include "leaf_probe/robot/ur_kinematics.h"
#include "leaf_probe/common/package_paths.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <limits>
#include <random>

namespace leaf_probe {
namespace {

const std::string kUrdfPath = packageDir() + "/config/urdf/ur10_leaf_probe.urdf";

JointVector randomJoints(std::mt19937& rng, double lo = -2.0 * M_PI, double hi = 2.0 * M_PI) {
  std::uniform_real_distribution<double> u(lo, hi);
  JointVector q;
  for (int j = 0; j < kNumJoints; ++j) q[j] = u(rng);
  return q;
}

double poseError(const Isometry& a, const Isometry& b) {
  return std::max((a.translation() - b.translation()).norm(), (a.linear() - b.linear()).cwiseAbs().maxCoeff());
}

TEST(UrKinematics, ZeroConfigurationMatchesPublishedUr10) {
  const UrKinematics k;
  const Isometry T = k.forward(JointVector::Zero());
  // Stretched arm along -x: x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
  EXPECT_NEAR(T.translation().x(), -1.1843, 1e-12);
  EXPECT_NEAR(T.translation().y(), -0.256141, 1e-12);
  EXPECT_NEAR(T.translation().z(), 0.0116, 1e-12);
  const auto origins = k.frameOrigins(JointVector::Zero());
  EXPECT_NEAR(origins[0].z(), 0.1273, 1e-12);
  EXPECT_NEAR(origins[1].x(), -0.612, 1e-12);
  EXPECT_NEAR(origins[3].y(), -0.163941, 1e-12);
}

TEST(UrKinematics, ForwardAllIsConsistentWithForwardAndOrigins) {
  const UrKinematics k;
  std::mt19937 rng(7);
  for (int n = 0; n < 100; ++n) {
    const JointVector q = randomJoints(rng);
    const auto frames = k.forwardAll(q);
    const auto origins = k.frameOrigins(q);
    EXPECT_LT(poseError(frames[5], k.forward(q)), 1e-12);
    Isometry chain = Isometry::Identity();
    for (int i = 0; i < kNumFrames; ++i) {
      chain = chain * k.link(i, q[i]);
      EXPECT_LT(poseError(chain, frames[i]), 1e-12);
      EXPECT_LT((origins[i] - frames[i].translation()).norm(), 1e-15);
    }
  }
}

TEST(UrKinematics, MatchesUrdfChainEvaluatedByKdl) {
  KDL::Tree tree;
  ASSERT_TRUE(kdl_parser::treeFromFile(kUrdfPath, tree)) << kUrdfPath;
  KDL::Chain chain;
  ASSERT_TRUE(tree.getChain("base_link", "tool0", chain));
  ASSERT_EQ(chain.getNrOfJoints(), static_cast<unsigned>(kNumJoints));
  KDL::Chain flange_chain;
  ASSERT_TRUE(tree.getChain("base_link", "flange", flange_chain));
  KDL::ChainFkSolverPos_recursive solver(chain);
  const UrKinematics k;
  std::mt19937 rng(11);
  double worst_position_m = 0.0;
  double worst_rotation = 0.0;
  for (int n = 0; n < 2000; ++n) {
    const JointVector q = randomJoints(rng);
    KDL::JntArray joints(kNumJoints);
    for (int j = 0; j < kNumJoints; ++j) joints(j) = q[j];
    KDL::Frame frame;
    ASSERT_GE(solver.JntToCart(joints, frame), 0);
    const Isometry T = k.forward(q);
    for (int r = 0; r < 3; ++r) {
      worst_position_m = std::max(worst_position_m, std::abs(frame.p(r) - T.translation()[r]));
      for (int c = 0; c < 3; ++c) worst_rotation = std::max(worst_rotation, std::abs(frame.M(r, c) - T.linear()(r, c)));
    }
  }
  EXPECT_LT(worst_position_m, 1e-9);
  EXPECT_LT(worst_rotation, 1e-9);
}

TEST(UrKinematics, UrdfSensorFramesMatchTheSharedNumbers) {
  KDL::Tree tree;
  ASSERT_TRUE(kdl_parser::treeFromFile(kUrdfPath, tree));
  auto fixedFrame = [&](const std::string& tip) {
    KDL::Chain c;
    EXPECT_TRUE(tree.getChain("flange", tip, c)) << tip;
    KDL::ChainFkSolverPos_recursive s(c);
    KDL::JntArray none(0);
    KDL::Frame f;
    s.JntToCart(none, f);
    return f;
  };
  const KDL::Frame tip = fixedFrame("probe_tip");
  EXPECT_NEAR(tip.p.x(), 0.0866, 1e-12);
  EXPECT_NEAR(tip.p.y(), 0.0268, 1e-12);
  EXPECT_NEAR(tip.p.z(), 0.2485, 1e-12);
  const KDL::Frame prof = fixedFrame("profilometer_optical_frame");
  EXPECT_NEAR(prof.p.x(), 0.076, 1e-12);
  EXPECT_NEAR(prof.p.z(), 0.094, 1e-12);
  // Rotation rows (0,1,0), (-1,0,0), (0,0,1).
  EXPECT_NEAR(prof.M(0, 1), 1.0, 1e-12);
  EXPECT_NEAR(prof.M(1, 0), -1.0, 1e-12);
  EXPECT_NEAR(prof.M(2, 2), 1.0, 1e-12);
  const KDL::Frame kinect = fixedFrame("kinect2_ir_optical_frame");
  EXPECT_NEAR(kinect.p.x(), -0.09, 1e-12);
  EXPECT_NEAR(kinect.p.z(), 0.07, 1e-12);
  EXPECT_NEAR(kinect.M(0, 0), 1.0, 1e-12);
  const KDL::Frame tool0 = fixedFrame("tool0");
  EXPECT_NEAR(tool0.p.Norm(), 0.0, 1e-15);
}

/// Near a singularity the analytic solutions merge and lose precision; the strict figures exclude them.
bool nearSingularity(const UrKinematics& k, const JointVector& q) {
  constexpr double kSingularSin = 1e-3;      // wrist (sin q5) and elbow (sin q3)
  constexpr double kShoulderMarginM = 1e-3;  // wrist centre within this of the d4 cylinder surface
  const Isometry T = k.forward(q);
  const Eigen::Vector3d p05 = T.translation() - k.dh().d_m[5] * T.linear().col(2);
  const double radius = std::hypot(p05.x(), p05.y());
  return std::abs(std::sin(q[4])) < kSingularSin || std::abs(std::sin(q[2])) < kSingularSin ||
         std::abs(radius - std::abs(k.dh().d_m[3])) < kShoulderMarginM;
}

TEST(UrKinematicsInverse, RoundTripOn100kRandomConfigurations) {
  const UrKinematics k;
  const JointLimits limits;  // the UR10's +-2 pi
  std::mt19937 rng(2013);
  constexpr int kSamples = 100000;
  int regular = 0;
  int regular_found = 0;
  int singular = 0;
  int singular_found = 0;
  int failures = 0;
  double worst_regular_residual = 0.0;
  double worst_residual = 0.0;
  size_t total_solutions = 0;
  for (int n = 0; n < kSamples; ++n) {
    const JointVector q = randomJoints(rng);
    const Isometry T = k.forward(q);
    const bool is_singular = nearSingularity(k, q);
    auto solutions = k.inverse(T, limits);
    if (!solutions) {
      ++failures;
      ADD_FAILURE() << "no IK solution for a reachable pose: " << solutions.error() << " q = " << q.transpose();
      continue;
    }
    bool found = false;
    for (const JointVector& s : *solutions) {
      EXPECT_TRUE(limits.contains(s));
      found = found || (s - q).cwiseAbs().maxCoeff() < 1e-6;
    }
    // FK residual of every distinct analytic solution (the unrolled variants differ by exact multiples of 2 pi).
    std::vector<JointVector> analytic;
    ASSERT_TRUE(k.analyticSolutions(T, 0.0, analytic).ok());
    for (const JointVector& s : analytic) {
      const double residual = poseError(k.forward(s), T);
      worst_residual = std::max(worst_residual, residual);
      if (!is_singular) worst_regular_residual = std::max(worst_regular_residual, residual);
    }
    total_solutions += solutions->size();
    if (is_singular) {
      ++singular;
      singular_found += found;
    } else {
      ++regular;
      regular_found += found;
    }
  }
  const double found_fraction = static_cast<double>(regular_found) / regular;
  std::printf(
      "IK round trip: %d configurations, %d away from singularities: original found in %d (%.5f%%), missing %d; "
      "%d near singularities: found in %d; worst residual %.3g (regular) / %.3g (all); %.1f solutions on average; "
      "%d failures\n",
      kSamples, regular, regular_found, 100.0 * found_fraction, regular - regular_found, singular, singular_found,
      worst_regular_residual, worst_residual, static_cast<double>(total_solutions) / kSamples, failures);
  EXPECT_GE(found_fraction, 0.999);
  EXPECT_LE(worst_regular_residual, 1e-9);
  EXPECT_LE(worst_residual, 1e-6);
  EXPECT_EQ(failures, 0);
}

TEST(UrKinematicsInverse, GenericPoseHasEightDistinctSolutions) {
  const UrKinematics k;
  JointVector q;
  q << 0.4, -1.2, 1.3, -0.9, 1.1, 0.3;
  std::vector<JointVector> analytic;
  ASSERT_TRUE(k.analyticSolutions(k.forward(q), 0.0, analytic).ok());
  EXPECT_EQ(analytic.size(), 8u);
  JointLimits pi_limits;
  pi_limits.lower.setConstant(-M_PI);
  pi_limits.upper.setConstant(M_PI);
  auto wrapped = k.inverse(k.forward(q), pi_limits);
  ASSERT_TRUE(wrapped.ok());
  EXPECT_EQ(wrapped->size(), 8u);
  // +-2 pi limits: every joint value in (-pi, pi] has exactly two variants.
  auto unrolled = k.inverse(k.forward(q));
  ASSERT_TRUE(unrolled.ok());
  EXPECT_EQ(unrolled->size(), 8u * 64u);
  // Limits that exclude the original's sign of q1 drop half of the shoulder solutions but keep the original.
  JointLimits tight = pi_limits;
  tight.lower[0] = 0.0;
  auto some = k.inverse(k.forward(q), tight);
  ASSERT_TRUE(some.ok());
  EXPECT_LT(some->size(), 8u);
  auto nearest = nearestSolution(*some, q);
  ASSERT_TRUE(nearest.has_value());
  EXPECT_LT((*nearest - q).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(UrKinematicsInverse, WristSingularityGivesValidSolutionsWithChosenQ6) {
  const UrKinematics k;
  JointVector q;
  q << 0.5, -1.0, 1.2, -0.7, 0.0, 0.8;  // q5 = 0: wrist 1 and wrist 3 axes are parallel
  const Isometry T = k.forward(q);
  for (double q6_reference : {0.0, 0.8, -2.0}) {
    auto solutions = k.inverse(T, JointLimits{}, q6_reference);
    ASSERT_TRUE(solutions.ok()) << solutions.error();
    ASSERT_FALSE(solutions->empty());
    int singular = 0;
    for (const JointVector& s : *solutions) {
      EXPECT_LT(poseError(k.forward(s), T), 1e-9);
      if (std::abs(std::sin(s[4])) < 1e-6) {
        ++singular;
        EXPECT_NEAR(std::remainder(s[5] - q6_reference, 2 * M_PI), 0.0, 1e-12);
      }
    }
    EXPECT_GT(singular, 0);
  }
  // With q6 = the original, the original itself comes back.
  auto with_reference = k.inverse(T, JointLimits{}, q[5]);
  ASSERT_TRUE(with_reference.ok());
  auto nearest = nearestSolution(*with_reference, q);
  EXPECT_LT((*nearest - q).cwiseAbs().maxCoeff(), 1e-9);
  // q5 = pi is the other singular wrist.
  q[4] = M_PI;
  auto flipped = k.inverse(k.forward(q));
  ASSERT_TRUE(flipped.ok()) << flipped.error();
  for (const JointVector& s : *flipped) EXPECT_LT(poseError(k.forward(s), k.forward(q)), 1e-9);
  // Nearly singular (|sin q5| ~ 1e-8): still exact.
  q[4] = 1e-8;
  auto nearly = k.inverse(k.forward(q));
  ASSERT_TRUE(nearly.ok()) << nearly.error();
  for (const JointVector& s : *nearly) EXPECT_LT(poseError(k.forward(s), k.forward(q)), 1e-9);
}

TEST(UrKinematicsInverse, InsideTheD4CylinderAndOutOfReachAreErrors) {
  const UrKinematics k;
  // Flange pointing down with the wrist centre on the base axis: inside the d4 cylinder.
  Isometry T = Isometry::Identity();
  T.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() << 0.05, 0.02, 0.5 - 0.0922;
  auto inside = k.inverse(T);
  ASSERT_FALSE(inside.ok());
  EXPECT_NE(inside.error().find("d4 cylinder"), std::string::npos) << inside.error();
  T.translation() << 3.0, 0.0, 0.5;
  auto far = k.inverse(T);
  ASSERT_FALSE(far.ok());
  EXPECT_NE(far.error().find("out of reach"), std::string::npos) << far.error();
}

TEST(UrKinematicsInverse, BadInputIsAnErrorNeverNaN) {
  const UrKinematics k;
  Isometry T = k.forward(JointVector::Constant(0.3));
  Isometry nan_pose = T;
  nan_pose.translation().x() = std::nan("");
  EXPECT_FALSE(k.inverse(nan_pose).ok());
  Isometry inf_pose = T;
  inf_pose.linear()(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(k.inverse(inf_pose).ok());
  Isometry scaled = T;
  scaled.linear() *= 1.01;
  auto r = k.inverse(scaled);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("orthonormal"), std::string::npos) << r.error();
  Isometry mirrored = T;
  mirrored.linear().col(2) *= -1.0;
  EXPECT_FALSE(k.inverse(mirrored).ok());
  EXPECT_FALSE(k.inverse(T, JointLimits{}, std::nan("")).ok());
  JointLimits inverted;
  inverted.lower.setConstant(1.0);
  inverted.upper.setConstant(-1.0);
  EXPECT_FALSE(k.inverse(T, inverted).ok());
  JointLimits nowhere;
  nowhere.lower.setConstant(10.0);
  nowhere.upper.setConstant(11.0);
  auto outside = k.inverse(T, nowhere);
  ASSERT_FALSE(outside.ok());
  EXPECT_NE(outside.error().find("joint limits"), std::string::npos) << outside.error();
}

TEST(NearestSolution, PicksMaxAbsNearestAndHandlesEmpty) {
  EXPECT_FALSE(nearestSolution({}, JointVector::Zero()).has_value());
  JointVector a = JointVector::Zero();
  JointVector b = JointVector::Zero();
  a[0] = 0.5;
  a[1] = 0.5;  // max-abs 0.5 (sum would be 1.0)
  b[2] = 0.8;  // max-abs 0.8
  auto best = nearestSolution({b, a}, JointVector::Zero());
  ASSERT_TRUE(best.has_value());
  EXPECT_EQ(*best, a);
}

}  // namespace
}  // namespace leaf_probe
