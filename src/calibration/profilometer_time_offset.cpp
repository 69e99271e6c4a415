#include "leaf_probe/calibration/profilometer_time_offset.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>

namespace leaf_probe {
namespace {

constexpr double kVelocityWindowS = 0.1;

std::string fmtMs(double s) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(3);
  os << s * 1e3 << " ms";
  return os.str();
}

struct Evaluation {
  double sse_m2 = 0.0;  ///< over the inliers
  size_t inliers = 0;
  std::vector<std::vector<char>> mask;  ///< per plate, per point (in the order the points were placed)
};

/// Which lines take part: per sweep, per line.
using LineSet = std::vector<std::vector<char>>;

class Problem {
 public:
  Problem(const std::vector<CalibrationSweep>& sweeps, const Isometry& X, const TimeOffsetConfig& config)
      : sweeps_(sweeps), X_(X), config_(config) {
    for (const CalibrationSweep& s : sweeps_) plates_ = std::max(plates_, s.plate + 1);
  }
  int plates() const { return plates_; }

  /// Lines whose stamp + dt lies inside their sweep's pose interval for every dt in [lo, hi].
  LineSet linesInside(double lo, double hi) const {
    LineSet set(sweeps_.size());
    for (size_t i = 0; i < sweeps_.size(); ++i) {
      const CalibrationSweep& s = sweeps_[i];
      set[i].assign(s.lines.size(), 0);
      if (s.poses.empty()) continue;
      for (size_t j = 0; j < s.lines.size(); ++j) {
        set[i][j] =
            s.lines[j].stamp_s + lo >= s.poses.front().stamp_s && s.lines[j].stamp_s + hi <= s.poses.back().stamp_s;
      }
    }
    return set;
  }

  /// Points of each plate placed with offset dt.
  std::vector<std::vector<Eigen::Vector3d>> place(double dt, const LineSet& lines) const {
    std::vector<std::vector<Eigen::Vector3d>> out(plates_);
    for (size_t i = 0; i < sweeps_.size(); ++i) {
      const CalibrationSweep& s = sweeps_[i];
      for (size_t j = 0; j < s.lines.size(); ++j) {
        if (!lines[i][j]) continue;
        Isometry T_flange;
        if (!interpolateFlangePose(s.poses, s.lines[j].stamp_s + dt, &T_flange)) continue;
        const Isometry T = T_flange * X_;
        for (const Eigen::Vector3d& q : s.lines[j].points) out[s.plate].push_back(T * q);
      }
    }
    return out;
  }

  /// The flange's velocity at each placed point (the order of place()), a central difference over +-window_s of the
  /// reported poses (clamped to the sweep): smooth, so the poses' own noise does not pose as information.
  std::vector<std::vector<Eigen::Vector3d>> velocities(double dt, const LineSet& lines, double window_s) const {
    std::vector<std::vector<Eigen::Vector3d>> out(plates_);
    for (size_t i = 0; i < sweeps_.size(); ++i) {
      const CalibrationSweep& s = sweeps_[i];
      for (size_t j = 0; j < s.lines.size(); ++j) {
        if (!lines[i][j]) continue;
        const double t = s.lines[j].stamp_s + dt;
        Isometry T_flange, T0, T1;
        if (!interpolateFlangePose(s.poses, t, &T_flange)) continue;
        const double t0 = std::max(s.poses.front().stamp_s, t - window_s);
        const double t1 = std::min(s.poses.back().stamp_s, t + window_s);
        Eigen::Vector3d v = Eigen::Vector3d::Zero();
        if (t1 > t0 && interpolateFlangePose(s.poses, t0, &T0) && interpolateFlangePose(s.poses, t1, &T1)) {
          v = (T1.translation() - T0.translation()) / (t1 - t0);
        }
        out[s.plate].insert(out[s.plate].end(), s.lines[j].points.size(), v);
      }
    }
    return out;
  }

  /// Planes fitted to the inliers (`mask` given: those; else trimmed twice at config.inlier_m).
  Evaluation evaluate(double dt, const LineSet& lines, const std::vector<std::vector<char>>* mask) const {
    ++evaluations_;
    Evaluation e;
    const auto points = place(dt, lines);
    e.mask.resize(points.size());
    for (size_t k = 0; k < points.size(); ++k) {
      const std::vector<Eigen::Vector3d>& p = points[k];
      if (p.size() < 3) continue;
      std::vector<char> in = mask ? (*mask)[k] : std::vector<char>(p.size(), 1);
      if (in.size() != p.size()) in.assign(p.size(), 1);
      Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
      double d = 0.0;
      const int rounds = mask ? 1 : 3;
      for (int round = 0; round < rounds; ++round) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        size_t n = 0;
        for (size_t i = 0; i < p.size(); ++i) {
          if (in[i]) mean += p[i], ++n;
        }
        if (n < 3) break;
        mean /= static_cast<double>(n);
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (size_t i = 0; i < p.size(); ++i) {
          if (in[i]) cov += (p[i] - mean) * (p[i] - mean).transpose();
        }
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
        normal = eig.eigenvectors().col(0);
        d = normal.dot(mean);
        if (!mask && round + 1 < rounds) {
          for (size_t i = 0; i < p.size(); ++i) in[i] = std::abs(normal.dot(p[i]) - d) <= config_.inlier_m;
        }
      }
      for (size_t i = 0; i < p.size(); ++i) {
        if (!in[i]) continue;
        const double r = normal.dot(p[i]) - d;
        e.sse_m2 += r * r;
        ++e.inliers;
      }
      e.mask[k] = std::move(in);
    }
    return e;
  }

  int evaluations() const { return evaluations_; }

 private:
  const std::vector<CalibrationSweep>& sweeps_;
  Isometry X_;
  TimeOffsetConfig config_;
  int plates_ = 0;
  mutable int evaluations_ = 0;
};

}  // namespace

bool interpolateFlangePose(const std::vector<StampedFlangePose>& poses, double stamp_s, Isometry* out) {
  if (poses.empty() || !std::isfinite(stamp_s)) return false;
  if (stamp_s < poses.front().stamp_s || stamp_s > poses.back().stamp_s) return false;
  const auto upper = std::upper_bound(poses.begin(), poses.end(), stamp_s,
                                      [](double s, const StampedFlangePose& p) { return s < p.stamp_s; });
  if (upper == poses.end()) {
    *out = poses.back().T_base_flange;
    return true;
  }
  if (upper == poses.begin()) {
    *out = poses.front().T_base_flange;
    return true;
  }
  const StampedFlangePose& p0 = *(upper - 1);
  const StampedFlangePose& p1 = *upper;
  const double span = p1.stamp_s - p0.stamp_s;
  const double w = span > 0.0 ? (stamp_s - p0.stamp_s) / span : 0.0;
  const Eigen::Quaterniond q0(p0.T_base_flange.linear()), q1(p1.T_base_flange.linear());
  Isometry T = Isometry::Identity();
  T.linear() = q0.slerp(w, q1).normalized().toRotationMatrix();
  T.translation() = (1.0 - w) * p0.T_base_flange.translation() + w * p1.T_base_flange.translation();
  *out = T;
  return true;
}

namespace {

/// Checks every sweep (a plate index, at least two finite flange poses sorted by stamp, finite lines) and counts
/// their lines and points into `result`.
Status checkSweeps(const std::vector<CalibrationSweep>& sweeps, TimeOffsetResult& result) {
  for (size_t i = 0; i < sweeps.size(); ++i) {
    const CalibrationSweep& s = sweeps[i];
    const std::string name = "time offset calibration: sweep " + std::to_string(i);
    if (s.plate < 0) return Error{name + ": negative plate index"};
    if (s.poses.size() < 2)
      return Error{name + ": needs at least 2 stamped flange poses, has " + std::to_string(s.poses.size())};
    for (size_t j = 0; j < s.poses.size(); ++j) {
      if (!std::isfinite(s.poses[j].stamp_s) || !s.poses[j].T_base_flange.matrix().allFinite()) {
        return Error{name + ": flange pose " + std::to_string(j) + " is not finite"};
      }
      if (j > 0 && s.poses[j].stamp_s < s.poses[j - 1].stamp_s) {
        return Error{name + ": flange poses are not sorted by stamp (pose " + std::to_string(j) + ")"};
      }
    }
    for (const TimedProfileLine& l : s.lines) {
      if (!std::isfinite(l.stamp_s)) return Error{name + ": a line stamp is not finite"};
      for (const Eigen::Vector3d& p : l.points) {
        if (!p.allFinite()) return Error{name + ": a line point is not finite"};
      }
      result.lines += 1;
      result.points += static_cast<int>(l.points.size());
    }
  }
  return Status::Ok();
}

struct CoarseMinimum {
  double dt = 0.0;
  double cost = INFINITY;  ///< mean squared distance; infinite: no offset had enough points on their plates
};

/// The coarse scan over +-max_abs_s: mean squared distance (the line set changes with dt near the sweep ends).
CoarseMinimum coarseScan(const Problem& problem, const TimeOffsetConfig& config) {
  CoarseMinimum best;
  const int steps = static_cast<int>(std::ceil(config.max_abs_s / config.coarse_step_s));
  for (int i = -steps; i <= steps; ++i) {
    const double dt = i * config.coarse_step_s;
    const Evaluation e = problem.evaluate(dt, problem.linesInside(dt, dt), nullptr);
    if (e.inliers < static_cast<size_t>(config.min_points)) continue;
    const double cost = e.sse_m2 / static_cast<double>(e.inliers);
    if (cost < best.cost) best.cost = cost, best.dt = dt;
  }
  return best;
}

/// Golden-section search for the minimum of `cost` in [lo, hi], until the interval is below `tolerance`: its centre.
template <typename Cost>
double goldenSectionMinimum(const Cost& cost, double lo, double hi, double tolerance) {
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = lo, b = hi;
  double c = b - phi * (b - a), d = a + phi * (b - a);
  double fc = cost(c), fd = cost(d);
  while (b - a > tolerance) {
    if (fc < fd) {
      b = d, d = c, fd = fc;
      c = b - phi * (b - a);
      fc = cost(c);
    } else {
      a = c, c = d, fc = fd;
      d = a + phi * (b - a);
      fd = cost(d);
    }
  }
  return 0.5 * (a + b);
}

/// What one plate's inliers tell about dt: the points' motion along the plate's normal per second of offset, less
/// what a change of the plane (offset, tilt) explains. 0 for a plate with fewer than 3 inliers.
double plateOffsetInformation(const std::vector<Eigen::Vector3d>& here, const std::vector<Eigen::Vector3d>& velocity,
                              const std::vector<char>& in) {
  if (here.size() < 3 || velocity.size() != here.size() || in.size() != here.size()) return 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  size_t count = 0;
  for (size_t i = 0; i < here.size(); ++i) {
    if (in[i]) mean += here[i], ++count;
  }
  if (count < 3) return 0.0;
  mean /= static_cast<double>(count);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < here.size(); ++i) {
    if (in[i]) cov += (here[i] - mean) * (here[i] - mean).transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d normal = eig.eigenvectors().col(0), t1 = eig.eigenvectors().col(1),
                        t2 = eig.eigenvectors().col(2);
  // Regress the sensitivity on the plane's own parameters (1, t1.p, t2.p) and keep the rest.
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
  double btb = 0.0;
  for (size_t i = 0; i < here.size(); ++i) {
    if (!in[i]) continue;
    const double sensitivity = normal.dot(velocity[i]);
    const Eigen::Vector3d row(1.0, t1.dot(here[i] - mean), t2.dot(here[i] - mean));
    AtA += row * row.transpose();
    Atb += row * sensitivity;
    btb += sensitivity * sensitivity;
  }
  const Eigen::Vector3d coef = AtA.ldlt().solve(Atb);
  return std::max(0.0, btb - coef.dot(Atb));
}

/// The information all sweeps carry about dt at the offset found (the points as placed there, their inlier mask).
double offsetInformation(const Problem& problem, double dt, const LineSet& lines,
                         const std::vector<std::vector<char>>& mask) {
  const auto here = problem.place(dt, lines), velocity = problem.velocities(dt, lines, kVelocityWindowS);
  double information = 0.0;
  for (size_t k = 0; k < here.size(); ++k) information += plateOffsetInformation(here[k], velocity[k], mask[k]);
  return information;
}

}  // namespace

Result<TimeOffsetResult> calibrateProfilometerTimeOffset(const std::vector<CalibrationSweep>& sweeps, const Isometry& X,
                                                         const TimeOffsetConfig& config) {
  if (sweeps.empty()) return Error{"time offset calibration: no sweeps"};
  if (!(config.max_abs_s > 0.0) || !(config.coarse_step_s > 0.0) || !(config.tolerance_s > 0.0)) {
    return Error{"time offset calibration: max_abs_s, coarse_step_s and tolerance_s must be positive"};
  }
  TimeOffsetResult result;
  if (auto s = checkSweeps(sweeps, result); !s) return s.failure();
  if (result.points < config.min_points) {
    return Error{"time offset calibration: " + std::to_string(result.points) + " points in all sweeps, need " +
                 std::to_string(config.min_points)};
  }
  Problem problem(sweeps, X, config);
  result.sweeps = static_cast<int>(sweeps.size());
  result.plates = problem.plates();

  const CoarseMinimum coarse = coarseScan(problem, config);
  if (!std::isfinite(coarse.cost)) {
    return Error{"time offset calibration: fewer than " + std::to_string(config.min_points) +
                 " points lie on their plates at any offset in +-" + fmtMs(config.max_abs_s)};
  }
  {
    const LineSet all = problem.linesInside(0.0, 0.0);
    const Evaluation zero = problem.evaluate(0.0, all, nullptr);
    result.rms_zero_m = zero.inliers ? std::sqrt(zero.sse_m2 / zero.inliers) : NAN;
  }

  // Refinement on a fixed line set and inlier mask (a smooth cost), golden section in the coarse basin.
  const double lo = coarse.dt - 2.0 * config.coarse_step_s, hi = coarse.dt + 2.0 * config.coarse_step_s;
  const double margin = 0.5 * config.coarse_step_s;
  const LineSet lines = problem.linesInside(lo - margin, hi + margin);
  const Evaluation at_best = problem.evaluate(coarse.dt, lines, nullptr);
  const auto* mask = &at_best.mask;
  auto cost = [&](double dt) { return problem.evaluate(dt, lines, mask).sse_m2; };
  const double dt = goldenSectionMinimum(cost, lo, hi, config.tolerance_s);
  const Evaluation final_eval = problem.evaluate(dt, lines, mask);
  const double n = static_cast<double>(final_eval.inliers);
  result.time_offset_s = dt;
  result.rms_m = std::sqrt(final_eval.sse_m2 / n);

  // Standard error from the information the sweeps carry about dt: var = sigma^2 / information.
  const double information = offsetInformation(problem, dt, lines, *mask);
  const double dof = n - 1.0 - 3.0 * result.plates;
  const double sigma2 = dof > 0.0 ? final_eval.sse_m2 / dof : INFINITY;
  result.standard_error_s = information > 0.0 ? std::sqrt(sigma2 / information) : INFINITY;
  result.evaluations = problem.evaluations();
  if (!(result.standard_error_s <= config.max_standard_error_s)) {
    return Error{"time offset calibration: the offset is not observed by these sweeps (standard error " +
                 (std::isfinite(result.standard_error_s) ? fmtMs(result.standard_error_s) : std::string("infinite")) +
                 " > " + fmtMs(config.max_standard_error_s) +
                 "): sweep each plate in both directions, crossing it (not parallel to it)"};
  }
  if (std::abs(dt) > config.max_abs_s - config.coarse_step_s) {
    result.warnings.push_back("the time offset " + fmtMs(dt) + " is at the edge of the search range +-" +
                              fmtMs(config.max_abs_s));
  }
  return result;
}

}  // namespace leaf_probe
