#include "leaf_probe/calibration/handeye_views.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "leaf_probe/calibration/guided_routine.h"

namespace leaf_probe {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

/// (I - R)^T (I - R) for the relative rotation R of a and b.
Eigen::Matrix3d pairInformation(const Isometry& a, const Isometry& b) {
  const Eigen::Matrix3d D = Eigen::Matrix3d::Identity() - a.linear().transpose() * b.linear();
  return D.transpose() * D;
}

double smallestEigenvalue(const Eigen::Matrix3d& S) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(S, Eigen::EigenvaluesOnly);
  return solver.eigenvalues()(0);
}

/// The selection's objective for a sum S over `pairs` pairs: the smallest eigenvalue of the mean, with a little of
/// the trace so that sets which are still singular (two poses, one axis) grow towards large rotations.
double objective(const Eigen::Matrix3d& S, size_t pairs) {
  if (pairs == 0) return 0.0;
  const Eigen::Matrix3d M = S / static_cast<double>(pairs);
  return smallestEigenvalue(M) + 1e-3 * M.trace();
}

}  // namespace

std::vector<Isometry> handEyeCandidateViews(const ChessboardSpec& spec, const Isometry& T_base_target,
                                            const PinholeIntrinsics& k, const HandEyeViewRanges& r, int count,
                                            unsigned seed) {
  const double sq = spec.square_m;
  const Eigen::Vector3d centre =
      T_base_target * Eigen::Vector3d((spec.inner_cols - 1) * sq / 2, (spec.inner_rows - 1) * sq / 2, 0.0);
  const Eigen::Vector3d normal = T_base_target.linear().col(2);
  // The board's outline as the IR image shows it (two squares beyond the inner corners).
  std::vector<Eigen::Vector3d> outline;
  for (double x : {-2.0 * sq, (spec.inner_cols + 1) * sq}) {
    for (double y : {-2.0 * sq, (spec.inner_rows + 1) * sq})
      outline.push_back(T_base_target * Eigen::Vector3d(x, y, 0));
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> distance(r.min_distance_m, r.max_distance_m);
  std::uniform_real_distribution<double> cos_tilt(std::cos(r.max_tilt_deg * kDegToRad),
                                                  std::cos(r.min_tilt_deg * kDegToRad));
  std::uniform_real_distribution<double> azimuth(0.0, 2.0 * M_PI), spin(-r.max_spin_deg, r.max_spin_deg),
      aim(-r.aim_m, r.aim_m);
  std::vector<Isometry> views;
  const int max_draws = 50 * std::max(count, 1);
  for (int draw = 0; draw < max_draws && static_cast<int>(views.size()) < count; ++draw) {
    // Directions uniform over the spherical cap of the tilt range (uniform in cos tilt and azimuth).
    const double tilt = std::acos(cos_tilt(rng));
    const Eigen::Matrix3d F = calibrationFrameWithZ(normal, azimuth(rng));
    const Eigen::Vector3d direction = (std::cos(tilt) * F.col(2) + std::sin(tilt) * F.col(0)).normalized();
    const Eigen::Vector3d eye = centre + distance(rng) * direction;
    const Eigen::Vector3d look = centre + Eigen::Vector3d(aim(rng), aim(rng), aim(rng)) - eye;
    Isometry T = Isometry::Identity();
    T.linear() = calibrationFrameWithZ(look, spin(rng) * kDegToRad);
    T.translation() = eye;
    const Isometry T_camera_base = T.inverse();
    bool inside = true;
    for (const Eigen::Vector3d& p : outline) {
      const Eigen::Vector3d c = T_camera_base * p;
      if (c.z() <= 0.0) {
        inside = false;
        break;
      }
      const double u = k.fx * c.x() / c.z() + k.cx, v = k.fy * c.y() / c.z() + k.cy;
      inside = inside && u >= r.image_margin_px && v >= r.image_margin_px && u <= k.width_px - r.image_margin_px &&
               v <= k.height_px - r.image_margin_px;
    }
    if (inside) views.push_back(T);
  }
  return views;
}

bool handEyeViewOccluded(const ChessboardSpec& spec, const Isometry& T_base_target, const Isometry& T_base_camera,
                         const std::vector<Eigen::Vector3d>& obstacles, double radius_m) {
  const Eigen::Vector3d eye = T_base_camera.translation();
  std::vector<Eigen::Vector3d> corners;
  for (int j = 0; j < spec.inner_rows; ++j) {
    for (int i = 0; i < spec.inner_cols; ++i) {
      corners.push_back(T_base_target * Eigen::Vector3d(i * spec.square_m, j * spec.square_m, 0.0));
    }
  }
  for (const Eigen::Vector3d& p : obstacles) {
    for (const Eigen::Vector3d& c : corners) {
      const Eigen::Vector3d d = c - eye;
      const double s = std::clamp((p - eye).dot(d) / d.squaredNorm(), 0.0, 1.0);
      // Not at the board itself: the last 2 cm of the sight line are the board's neighbourhood.
      if (s * d.norm() < d.norm() - 0.02 && (eye + s * d - p).norm() < radius_m) return true;
    }
  }
  return false;
}

double handEyeConditioning(const std::vector<Isometry>& poses) {
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  size_t pairs = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    for (size_t j = i + 1; j < poses.size(); ++j, ++pairs) S += pairInformation(poses[i], poses[j]);
  }
  return pairs == 0 ? 0.0 : std::max(0.0, smallestEigenvalue(S / static_cast<double>(pairs)));
}

std::vector<size_t> selectHandEyeViews(const std::vector<Isometry>& candidates, int count,
                                       const std::vector<size_t>& fixed, const std::vector<bool>& excluded) {
  const size_t n = candidates.size();
  std::vector<bool> in(n, false), usable(n, true);
  for (size_t i = 0; i < n && i < excluded.size(); ++i) usable[i] = !excluded[i];
  std::vector<size_t> set;
  for (size_t f : fixed) {
    if (f < n && !in[f]) {
      in[f] = true;
      set.push_back(f);
    }
  }
  const size_t n_fixed = set.size();
  const size_t target = static_cast<size_t>(std::max(count, 0));
  if (set.size() >= target) return set;
  // Pair information, computed once.
  std::vector<Eigen::Matrix3d> G(n * n, Eigen::Matrix3d::Zero());
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) G[i * n + j] = G[j * n + i] = pairInformation(candidates[i], candidates[j]);
  }
  auto sumWith = [&](const std::vector<size_t>& members, size_t c, size_t skip) {
    Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
    for (size_t m : members) {
      if (m != skip) s += G[c * n + m];
    }
    return s;
  };
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (size_t a = 0; a < set.size(); ++a) {
    for (size_t b = a + 1; b < set.size(); ++b) S += G[set[a] * n + set[b]];
  }
  auto pairsOf = [](size_t m) { return m * (m - 1) / 2; };
  while (set.size() < target) {
    double best = -1.0;
    size_t best_c = n;
    for (size_t c = 0; c < n; ++c) {
      if (in[c] || !usable[c]) continue;
      // From an empty set any first candidate does (the second is then the one most rotated from it, and the
      // exchange pass revisits both).
      const double score = set.empty() ? 0.0 : objective(S + sumWith(set, c, n), pairsOf(set.size() + 1));
      if (score > best) {
        best = score;
        best_c = c;
      }
    }
    if (best_c == n) break;
    S += sumWith(set, best_c, n);
    in[best_c] = true;
    set.push_back(best_c);
  }
  // Exchange: swap a non-fixed member for an outside candidate while the measure rises.
  const size_t pairs = pairsOf(set.size());
  double current = objective(S, pairs);
  for (int round = 0; round < 5; ++round) {
    bool improved = false;
    for (size_t slot = n_fixed; slot < set.size(); ++slot) {
      const size_t m = set[slot];
      const Eigen::Matrix3d without = S - sumWith(set, m, m);
      double best = current;
      size_t best_c = n;
      for (size_t c = 0; c < n; ++c) {
        if (in[c] || !usable[c]) continue;
        const double score = objective(without + sumWith(set, c, m), pairs);
        if (score > best + 1e-12) {
          best = score;
          best_c = c;
        }
      }
      if (best_c != n) {
        S = without + sumWith(set, best_c, m);
        in[m] = false;
        in[best_c] = true;
        set[slot] = best_c;
        current = best;
        improved = true;
      }
    }
    if (!improved) break;
  }
  return set;
}

}  // namespace leaf_probe
