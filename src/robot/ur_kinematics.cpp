#include "leaf_probe/robot/ur_kinematics.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace leaf_probe {
namespace {

// FK residual above which an analytic candidate is discarded (metres, and rotation-matrix elements).
constexpr double kMaxResidual = 1e-6;
// Tolerance for clamping acos/asin arguments that round-off pushed just outside [-1, 1].
constexpr double kClampTolerance = 1e-9;
// Below this |sin q5| the wrist is singular: q4 and q6 rotate about the same axis and only q4 + q6 is determined.
constexpr double kWristSingularSin = 1e-10;
// Two solutions closer than this (max-abs joint difference, rad) are the same solution.
constexpr double kDuplicateRad = 1e-9;
// Accepted deviation of R^T R from identity and of det(R) from 1 for an input rotation.
constexpr double kOrthonormalTolerance = 1e-6;
// At most this many 2*pi variants of one joint value are returned (limits up to +-5*pi).
constexpr int kMaxVariants = 5;

/// Rigid transform as rotation + translation: the IK's inner loop avoids Isometry's 4x4 storage and products.
struct Rigid {
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
};

/// T_{i-1,i} = Rz(theta) Tz(d) Tx(a) Rx(alpha) (standard DH), from cos/sin of theta and alpha.
inline Rigid dhTransform(double ct, double st, double d, double a, double cos_alpha, double sin_alpha) {
  Rigid T;
  T.R << ct, -st * cos_alpha, st * sin_alpha,  //
      st, ct * cos_alpha, -ct * sin_alpha,     //
      0.0, sin_alpha, cos_alpha;
  T.p << a * ct, a * st, d;
  return T;
}

/// (R, p) <- (R, p) * DH(theta, d, a, alpha), written out on the rotation columns (~30 flops).
inline void appendLink(Eigen::Matrix3d& R, Eigen::Vector3d& p, double ct, double st, double d, double a,
                       double cos_alpha, double sin_alpha) {
  const Eigen::Vector3d r0 = R.col(0);
  const Eigen::Vector3d r1 = R.col(1);
  const Eigen::Vector3d r2 = R.col(2);
  const Eigen::Vector3d u = ct * r0 + st * r1;
  const Eigen::Vector3d v = ct * r1 - st * r0;
  p += a * u + d * r2;
  R.col(0) = u;
  R.col(1) = cos_alpha * v + sin_alpha * r2;
  R.col(2) = cos_alpha * r2 - sin_alpha * v;
}

inline Rigid compose(const Rigid& a, const Rigid& b) {
  Rigid T;
  T.R.noalias() = a.R * b.R;
  T.p.noalias() = a.R * b.p;
  T.p += a.p;
  return T;
}

inline Rigid rigidInverse(const Rigid& a) {
  Rigid T;
  T.R = a.R.transpose();
  T.p.noalias() = -(T.R * a.p);
  return T;
}

Isometry toIsometry(const Eigen::Matrix3d& R, const Eigen::Vector3d& p) {
  Isometry T = Isometry::Identity();
  T.linear() = R;
  T.translation() = p;
  return T;
}

/// Wraps to (-pi, pi]; the IK's angles are sums of at most three atan2 results, so a few steps suffice.
double wrapToPi(double angle) {
  if (std::abs(angle) > 8.0 * M_PI) angle = std::remainder(angle, 2.0 * M_PI);  // e.g. a caller's q6 reference
  while (angle > M_PI) angle -= 2.0 * M_PI;
  while (angle <= -M_PI) angle += 2.0 * M_PI;
  return angle;
}

/// acos/asin argument: clamps round-off just outside [-1, 1], rejects anything further.
bool clampUnit(double& value) {
  if (std::abs(value) > 1.0 + kClampTolerance) return false;
  value = std::clamp(value, -1.0, 1.0);
  return true;
}

double poseResidual(const Rigid& a, const Rigid& b) {
  const double position = (a.p - b.p).norm();
  const double rotation = (a.R - b.R).cwiseAbs().maxCoeff();
  return std::max(position, rotation);
}

/// Appends every 2*pi variant of `q` (already wrapped to (-pi, pi]) whose joints lie within `limits`.
void appendUnrolled(const JointVector& q, const JointLimits& limits, std::vector<JointVector>& out) {
  constexpr double kTwoPi = 2.0 * M_PI;
  JointVector first;
  std::array<int, kNumJoints> counts{};
  bool single = true;
  for (int j = 0; j < kNumJoints; ++j) {
    double start = q[j] + kTwoPi * std::ceil((limits.lower[j] - q[j]) / kTwoPi);
    if (start < limits.lower[j]) start += kTwoPi;  // round-off in the division
    if (start > limits.upper[j]) return;
    counts[j] = std::min(kMaxVariants, 1 + static_cast<int>(std::floor((limits.upper[j] - start) / kTwoPi)));
    first[j] = start;
    single = single && counts[j] == 1;
  }
  if (single) {
    out.push_back(first);
    return;
  }
  std::array<int, kNumJoints> index{};
  while (true) {
    JointVector v;
    for (int j = 0; j < kNumJoints; ++j) v[j] = first[j] + kTwoPi * index[j];
    out.push_back(v);
    int j = 0;
    while (j < kNumJoints && ++index[j] == counts[j]) index[j++] = 0;
    if (j == kNumJoints) break;
  }
}

// The IK target's checks: finite, with an orthonormal right-handed rotation R and a last row (0, 0, 0, 1); and a
// finite q6 for the singular wrist.
Status checkTarget(const Eigen::Matrix4d& m, const Eigen::Matrix3d& R, double q6_if_singular_rad) {
  if (!m.allFinite()) return Error{"inverse kinematics: the target pose contains non-finite values"};
  if (!std::isfinite(q6_if_singular_rad)) return Error{"inverse kinematics: the singular-wrist q6 is not finite"};
  const double orthonormality_error = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthonormality_error > kOrthonormalTolerance || R.determinant() < 0.0) {
    std::ostringstream msg;
    msg << "inverse kinematics: the target rotation is not orthonormal and right-handed (|R^T R - I| = "
        << orthonormality_error << ", det = " << R.determinant() << ")";
    return Error{msg.str()};
  }
  if (std::abs(m(3, 0)) + std::abs(m(3, 1)) + std::abs(m(3, 2)) + std::abs(m(3, 3) - 1.0) > kOrthonormalTolerance) {
    return Error{"inverse kinematics: the target pose's last row is not (0, 0, 0, 1)"};
  }
  return Status::Ok();
}

// Shoulder pan: the origin of frame 5 (p05, the wrist centre) lies at distance d4 from the plane of the arm (along
// z1, Hawkins 2013). The two candidates for q1 (unwrapped), or why there is none.
Status shoulderPanCandidates(const Eigen::Vector3d& p05, double d4, std::array<double, 2>& q1_candidates) {
  const double radius = std::hypot(p05.x(), p05.y());
  if (radius < std::abs(d4) * (1.0 - kClampTolerance)) {
    std::ostringstream msg;
    msg << "inverse kinematics: no solution, the wrist centre lies inside the d4 cylinder (distance " << radius
        << " m from the base axis < d4 = " << std::abs(d4) << " m)";
    return Error{msg.str()};
  }
  double ratio = radius > 0.0 ? d4 / radius : 1.0;
  clampUnit(ratio);
  const double phi = std::atan2(p05.y(), p05.x());
  const double shoulder_offset = std::asin(ratio);
  q1_candidates = {phi + shoulder_offset, phi + M_PI - shoulder_offset};
  return Status::Ok();
}

}  // namespace

DhParameters DhParameters::ur10() {
  DhParameters dh;
  dh.d_m = {0.1273, 0.0, 0.0, 0.163941, 0.1157, 0.0922};
  dh.a_m = {0.0, -0.612, -0.5723, 0.0, 0.0, 0.0};
  dh.alpha_rad = {M_PI / 2.0, 0.0, 0.0, M_PI / 2.0, -M_PI / 2.0, 0.0};
  return dh;
}

UrKinematics::UrKinematics(const DhParameters& dh) : dh_(dh) {
  for (int i = 0; i < kNumJoints; ++i) {
    // Exact zeros for the UR's +-pi/2 and 0 twists keep FK bit-identical to the closed-form IK structure.
    cos_alpha_[i] = std::abs(std::cos(dh.alpha_rad[i])) < 1e-15 ? 0.0 : std::cos(dh.alpha_rad[i]);
    sin_alpha_[i] = std::abs(std::sin(dh.alpha_rad[i])) < 1e-15 ? 0.0 : std::sin(dh.alpha_rad[i]);
  }
}

Isometry UrKinematics::link(int i, double q) const {
  double st = 0.0;
  double ct = 0.0;
  ::sincos(q, &st, &ct);
  return linkSinCos(i, ct, st);
}

Isometry UrKinematics::linkSinCos(int i, double cos_q, double sin_q) const {
  const Rigid T = dhTransform(cos_q, sin_q, dh_.d_m[i], dh_.a_m[i], cos_alpha_[i], sin_alpha_[i]);
  return toIsometry(T.R, T.p);
}

Isometry UrKinematics::forwardSinCos(const std::array<double, kNumJoints>& cos_q,
                                     const std::array<double, kNumJoints>& sin_q) const {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < kNumJoints; ++i) {
    appendLink(R, p, cos_q[i], sin_q[i], dh_.d_m[i], dh_.a_m[i], cos_alpha_[i], sin_alpha_[i]);
  }
  return toIsometry(R, p);
}

Isometry UrKinematics::forward(const JointVector& q) const {
  std::array<double, kNumJoints> c{};
  std::array<double, kNumJoints> s{};
  for (int i = 0; i < kNumJoints; ++i) ::sincos(q[i], &s[i], &c[i]);
  return forwardSinCos(c, s);
}

std::array<Isometry, kNumFrames> UrKinematics::forwardAll(const JointVector& q) const {
  std::array<Isometry, kNumFrames> frames;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < kNumJoints; ++i) {
    double st = 0.0;
    double ct = 0.0;
    ::sincos(q[i], &st, &ct);
    appendLink(R, p, ct, st, dh_.d_m[i], dh_.a_m[i], cos_alpha_[i], sin_alpha_[i]);
    frames[i] = toIsometry(R, p);
  }
  return frames;
}

std::array<Eigen::Vector3d, kNumFrames> UrKinematics::frameOrigins(const JointVector& q) const {
  const auto frames = forwardAll(q);
  std::array<Eigen::Vector3d, kNumFrames> origins;
  for (int i = 0; i < kNumFrames; ++i) origins[i] = frames[i].translation();
  return origins;
}

Result<std::vector<JointVector>> UrKinematics::inverse(const Isometry& T_base_flange, const JointLimits& limits) const {
  return inverse(T_base_flange, limits, 0.0);
}

Result<std::vector<JointVector>> UrKinematics::inverse(const Isometry& T_base_flange, const JointLimits& limits,
                                                       double q6_if_singular_rad) const {
  std::vector<JointVector> analytic;
  if (Status status = analyticSolutions(T_base_flange, q6_if_singular_rad, analytic); !status) {
    return Error{status.error()};
  }
  if (!limits.lower.allFinite() || !limits.upper.allFinite() || (limits.lower.array() > limits.upper.array()).any()) {
    return Error{"inverse kinematics: joint limits must be finite with lower <= upper"};
  }
  std::vector<JointVector> solutions;
  solutions.reserve(analytic.size() * 4);
  for (const JointVector& q : analytic) appendUnrolled(q, limits, solutions);
  if (solutions.empty()) {
    return Error{"inverse kinematics: " + std::to_string(analytic.size()) +
                 " analytic solution(s) exist but none lies within the joint limits"};
  }
  return solutions;
}

Status UrKinematics::analyticSolutions(const Isometry& T, double q6_if_singular_rad,
                                       std::vector<JointVector>& out) const {
  out.clear();
  out.reserve(8);
  const Eigen::Matrix3d R = T.linear();
  if (Status status = checkTarget(T.matrix(), R, q6_if_singular_rad); !status) return status;
  const Rigid target{R, T.translation()};

  const double a2 = dh_.a_m[1];
  const double a3 = dh_.a_m[2];
  const double d4 = dh_.d_m[3];
  const double d6 = dh_.d_m[5];
  const Eigen::Vector3d p06 = T.translation();
  const Eigen::Vector3d z6 = R.col(2);
  const Eigen::Vector3d x6 = R.col(0);
  const Eigen::Vector3d y6 = R.col(1);

  std::array<double, 2> q1_candidates{};
  if (Status status = shoulderPanCandidates(p06 - d6 * z6, d4, q1_candidates); !status) return status;

  bool reach_failed = false;
  // Joint sines and cosines of the candidate being built; the FK check evaluates them from the returned angles.
  std::array<double, kNumJoints> c{};
  std::array<double, kNumJoints> s{};
  for (double q1_raw : q1_candidates) {
    const double q1 = wrapToPi(q1_raw);
    ::sincos(q1, &s[0], &c[0]);
    const double s1 = s[0];
    const double c1 = c[0];
    const Rigid T_0_1 = dhTransform(c1, s1, dh_.d_m[0], dh_.a_m[0], cos_alpha_[0], sin_alpha_[0]);
    const Rigid T_1_6 = compose(rigidInverse(T_0_1), target);
    // z1 = (sin q1, -cos q1, 0) expressed in the flange frame is (sin q5 cos q6, -sin q5 sin q6, cos q5). Taking
    // q5 from atan2 of both components (not acos of cos q5 alone) keeps it exact near the singular wrist.
    const double zx = x6.x() * s1 - x6.y() * c1;
    const double zy = y6.x() * s1 - y6.y() * c1;
    const double zz = z6.x() * s1 - z6.y() * c1;
    const double s5_abs = std::hypot(zx, zy);
    const double q5_abs = std::atan2(s5_abs, zz);
    for (double sign5 : {1.0, -1.0}) {
      const double q5 = wrapToPi(sign5 * q5_abs);
      double q6 = q6_if_singular_rad;
      if (s5_abs > kWristSingularSin) q6 = std::atan2(-sign5 * zy, sign5 * zx);
      q6 = wrapToPi(q6);
      ::sincos(q5, &s[4], &c[4]);
      ::sincos(q6, &s[5], &c[5]);
      // Frame 4 from the target and the wrist, then a planar 2-link problem for q2, q3 in frame 1.
      Rigid T_4_6 = dhTransform(c[4], s[4], dh_.d_m[4], dh_.a_m[4], cos_alpha_[4], sin_alpha_[4]);
      appendLink(T_4_6.R, T_4_6.p, c[5], s[5], dh_.d_m[5], dh_.a_m[5], cos_alpha_[5], sin_alpha_[5]);
      const Rigid T_1_4 = compose(T_1_6, rigidInverse(T_4_6));
      const double x = T_1_4.p.x();
      const double y = T_1_4.p.y();
      double c3 = (x * x + y * y - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
      if (!clampUnit(c3)) {
        reach_failed = true;
        continue;
      }
      const double q3_abs = std::acos(c3);
      const double s3_abs = std::sqrt(std::max(0.0, 1.0 - c3 * c3));
      // sin is odd and cos even: one sincos serves both elbow signs of the returned q3 = +-q3_abs.
      double sin_q3_abs = 0.0;
      double cos_q3_abs = 0.0;
      ::sincos(q3_abs, &sin_q3_abs, &cos_q3_abs);
      const double to_wrist = std::atan2(y, x);
      const double elbow_offset = std::atan2(a3 * s3_abs, a2 + a3 * c3);
      const double q234 = std::atan2(T_1_4.R(1, 0), T_1_4.R(0, 0));
      for (double sign3 : {1.0, -1.0}) {
        const double q3 = sign3 * q3_abs;
        const double q2 = wrapToPi(to_wrist - sign3 * elbow_offset);
        const double q4 = wrapToPi(q234 - q2 - q3);
        JointVector q;
        q << q1, q2, q3, q4, q5, q6;
        // FK of the returned angles: frame 1 and the wrist (frames 4..6) are shared by the candidates, both built
        // from sincos of the final q1, q5, q6; joints 2..4 are evaluated here.
        ::sincos(q2, &s[1], &c[1]);
        s[2] = sign3 * sin_q3_abs;
        c[2] = cos_q3_abs;
        ::sincos(q4, &s[3], &c[3]);
        Rigid T_0_4 = T_0_1;
        for (int i = 1; i <= 3; ++i) {
          appendLink(T_0_4.R, T_0_4.p, c[i], s[i], dh_.d_m[i], dh_.a_m[i], cos_alpha_[i], sin_alpha_[i]);
        }
        if (poseResidual(compose(T_0_4, T_4_6), target) > kMaxResidual) continue;
        const bool duplicate = std::any_of(out.begin(), out.end(), [&](const JointVector& other) {
          return (other - q).cwiseAbs().maxCoeff() < kDuplicateRad;
        });
        if (!duplicate) out.push_back(q);
      }
    }
  }
  if (out.empty()) {
    return Error{reach_failed ? "inverse kinematics: no solution, the target is out of reach of the arm"
                              : "inverse kinematics: no solution for the target orientation at this position"};
  }
  return Status::Ok();
}

std::optional<JointVector> nearestSolution(const std::vector<JointVector>& solutions, const JointVector& reference) {
  if (solutions.empty()) return std::nullopt;
  const JointVector* best = &solutions.front();
  double best_distance = (solutions.front() - reference).cwiseAbs().maxCoeff();
  for (const JointVector& q : solutions) {
    const double distance = (q - reference).cwiseAbs().maxCoeff();
    if (distance < best_distance) {
      best_distance = distance;
      best = &q;
    }
  }
  return *best;
}

}  // namespace leaf_probe
