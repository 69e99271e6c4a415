#include "leaf_probe/calibration/profilometer_calibration.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "leaf_probe/calibration/calibration_files.h"

namespace leaf_probe {
namespace {

struct PlaneFit {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  double rms_m = 0.0;
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();  // ascending, of the covariance
};

PlaneFit fitPlane(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
  cov /= static_cast<double>(points.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  PlaneFit fit;
  fit.normal = eig.eigenvectors().col(0);
  fit.d = fit.normal.dot(mean);
  fit.eigenvalues = eig.eigenvalues();
  fit.rms_m = std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
  return fit;
}

Eigen::Matrix3d projectToSO3(const Eigen::Matrix3d& M) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

std::vector<std::vector<Eigen::Vector3d>> toBase(const std::vector<PlateObservation>& plates, const Isometry& X) {
  std::vector<std::vector<Eigen::Vector3d>> out(plates.size());
  for (size_t k = 0; k < plates.size(); ++k) {
    for (const ProfileSample& line : plates[k].lines) {
      const Isometry T = line.T_base_flange * X;
      for (const auto& q : line.points) out[k].push_back(T * q);
    }
  }
  return out;
}

CalibrationIteration evaluate(const std::vector<std::vector<Eigen::Vector3d>>& base, std::vector<PlaneFit>& fits,
                              int iteration) {
  CalibrationIteration it;
  it.iteration = iteration;
  fits.clear();
  double sum = 0.0;
  size_t n = 0;
  for (const auto& points : base) {
    fits.push_back(fitPlane(points));
    it.plane_rms_m.push_back(fits.back().rms_m);
    sum += fits.back().rms_m * fits.back().rms_m * points.size();
    n += points.size();
  }
  it.rms_m = std::sqrt(sum / std::max<size_t>(n, 1));
  return it;
}

/// Checks every plate pose's lines (enough of them, finite flange poses, enough finite points) and counts the lines
/// and points into `result`.
Status checkPlates(const std::vector<PlateObservation>& plates, const ProfilometerCalibrationConfig& config,
                   ProfilometerCalibrationResult& result) {
  for (size_t k = 0; k < plates.size(); ++k) {
    const auto& lines = plates[k].lines;
    if (static_cast<int>(lines.size()) < config.min_lines_per_plane) {
      return Error{"profilometer calibration: plate pose " + std::to_string(k) + " has " +
                   std::to_string(lines.size()) + " lines, needs at least " +
                   std::to_string(config.min_lines_per_plane) + " non-collinear ones"};
    }
    for (size_t j = 0; j < lines.size(); ++j) {
      const std::string where = "plate pose " + std::to_string(k) + " line " + std::to_string(j);
      if (!lines[j].T_base_flange.matrix().allFinite()) {
        return Error{"profilometer calibration: " + where + ": the flange pose is not finite"};
      }
      if (static_cast<int>(lines[j].points.size()) < config.min_points_per_line) {
        return Error{"profilometer calibration: " + where + " has " + std::to_string(lines[j].points.size()) +
                     " points (the plate is not in view?), needs " + std::to_string(config.min_points_per_line)};
      }
      for (const auto& q : lines[j].points) {
        if (!q.allFinite()) return Error{"profilometer calibration: " + where + " has a non-finite point"};
      }
      ++result.lines;
      result.points += static_cast<int>(lines[j].points.size());
    }
  }
  return Status::Ok();
}

/// Degenerate sets, judged on the planes fitted with the initial guess (a few mm / degrees off does not change
/// them): lines collinear on a plate, or plate normals that do not span three directions.
Status checkGeometry(const std::vector<PlaneFit>& fits, const ProfilometerCalibrationConfig& config) {
  const int planes = static_cast<int>(fits.size());
  Eigen::MatrixXd normals(planes, 3);
  for (int k = 0; k < planes; ++k) {
    const double spread = std::sqrt(std::max(0.0, fits[k].eigenvalues(1)));
    if (spread < config.min_line_spread_m) {
      char buf[200];
      std::snprintf(buf, sizeof(buf), "spread across the lines %.2f mm < %.2f mm", spread * 1e3,
                    config.min_line_spread_m * 1e3);
      return Error{"profilometer calibration: the lines on plate pose " + std::to_string(k) + " are collinear (" + buf +
                   "): scan it with lines in different places or directions"};
    }
    normals.row(k) = fits[k].normal.transpose() * (fits[k].normal.z() < 0.0 ? -1.0 : 1.0);
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> normal_svd(normals);
  const double normal_spread = normal_svd.singularValues()(2) / std::sqrt(static_cast<double>(planes));
  if (normal_spread < config.min_normal_spread) {
    char buf[200];
    std::snprintf(buf, sizeof(buf), "%.3f < %.3f", normal_spread, config.min_normal_spread);
    return Error{std::string("profilometer calibration: the plate poses are (nearly) parallel or all tilted about "
                             "one axis (normal spread ") +
                 buf + "): tilt the plate in at least three different directions"};
  }
  return Status::Ok();
}

/// One least-squares update of X and of the planes together, linearised at the current X and PCA planes:
///   r = n_k . (T_base_flange (R_X q + t_X)) - d_k,
///   dr = (q x R_X^T R_bf^T n) . w + (R_bf^T n) . dt + (B_k^T p) . a_k - dd_k
/// with R_X <- R_X (I + [w]x) projected onto SO(3), t_X <- t_X + dt, n_k <- n_k + B_k a_k. Returns the new X.
Result<Isometry> gaussNewtonStep(const std::vector<PlateObservation>& plates, const std::vector<PlaneFit>& fits,
                                 const Isometry& X) {
  const int planes = static_cast<int>(plates.size());
  const int unknowns = 6 + 3 * planes;
  Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(unknowns, unknowns);
  Eigen::VectorXd Jtr = Eigen::VectorXd::Zero(unknowns);
  const Eigen::Matrix3d& R = X.linear();
  Eigen::VectorXd row = Eigen::VectorXd::Zero(unknowns);
  for (int k = 0; k < planes; ++k) {
    const Eigen::Vector3d& n = fits[k].normal;
    Eigen::Matrix<double, 3, 2> B;
    B.col(0) = n.unitOrthogonal();
    B.col(1) = n.cross(B.col(0));
    const int pk = 6 + 3 * k;
    for (const ProfileSample& line : plates[k].lines) {
      const Eigen::Vector3d a = line.T_base_flange.linear().transpose() * n;
      const Eigen::Vector3d a_scanner = R.transpose() * a;
      const Isometry T = line.T_base_flange * X;
      for (const auto& q : line.points) {
        const Eigen::Vector3d p = T * q;
        const double r = n.dot(p) - fits[k].d;
        row.setZero();
        row.segment<3>(0) = q.cross(a_scanner);
        row.segment<3>(3) = a;
        row.segment<2>(pk) = B.transpose() * p;
        row(pk + 2) = -1.0;
        // Only the 6 + 3 non-zero columns contribute; accumulate those blocks.
        for (int i : {0, 1, 2, 3, 4, 5, pk, pk + 1, pk + 2}) {
          Jtr(i) += row(i) * r;
          for (int j : {0, 1, 2, 3, 4, 5, pk, pk + 1, pk + 2}) JtJ(i, j) += row(i) * row(j);
        }
      }
    }
  }
  const Eigen::VectorXd delta = -JtJ.ldlt().solve(Jtr);
  if (!delta.allFinite()) return Error{"profilometer calibration: the least-squares update failed (degenerate data)"};
  const Eigen::Vector3d w = delta.segment<3>(0);
  Eigen::Matrix3d W;
  W << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  Isometry X_new = Isometry::Identity();
  X_new.linear() = projectToSO3(R * (Eigen::Matrix3d::Identity() + W));
  X_new.translation() = X.translation() + delta.segment<3>(3);
  return X_new;
}

}  // namespace

Result<ProfilometerCalibrationResult> calibrateProfilometerPlanar(const std::vector<PlateObservation>& plates,
                                                                  const Isometry& initial,
                                                                  const ProfilometerCalibrationConfig& config) {
  const int planes = static_cast<int>(plates.size());
  if (planes < config.min_planes) {
    return Error{"profilometer calibration needs at least " + std::to_string(config.min_planes) + " plate poses, got " +
                 std::to_string(planes)};
  }
  if (!initial.matrix().allFinite()) return Error{"profilometer calibration: the initial guess is not finite"};
  ProfilometerCalibrationResult result;
  result.planes = planes;
  if (auto s = checkPlates(plates, config, result); !s) return s.failure();

  Isometry X = initial;
  std::vector<PlaneFit> fits;
  auto base = toBase(plates, X);
  result.iterations.push_back(evaluate(base, fits, 0));
  if (auto s = checkGeometry(fits, config); !s) return s.failure();

  for (int iteration = 1; iteration <= config.max_iterations; ++iteration) {
    auto X_new = gaussNewtonStep(plates, fits, X);
    if (!X_new) return X_new.failure();
    const double dt = (X_new->translation() - X.translation()).norm();
    const double dr = Eigen::AngleAxisd(X_new->linear().transpose() * X.linear()).angle();
    X = *X_new;
    // The planes again by PCA at the new X (the least-squares plane for given points).
    base = toBase(plates, X);
    result.iterations.push_back(evaluate(base, fits, iteration));
    result.solver_iterations = iteration;
    if (dt < config.translation_tolerance_m && dr < config.rotation_tolerance_rad) {
      result.converged = true;
      break;
    }
  }
  result.T_flange_scanner = X;
  for (const PlaneFit& f : fits) result.planes_base.emplace_back(f.normal.x(), f.normal.y(), f.normal.z(), f.d);
  if (!result.converged) {
    result.warnings.push_back("did not converge in " + std::to_string(config.max_iterations) + " iterations");
  }
  if (auto w = farFromCadWarning("the profilometer mount", X, initial); !w.empty()) result.warnings.push_back(w);
  return result;
}

std::string formatConvergenceTable(const ProfilometerCalibrationResult& r) {
  std::ostringstream os;
  char buf[64];
  os << "iteration";
  for (int k = 0; k < r.planes; ++k) {
    std::snprintf(buf, sizeof(buf), " %8s", ("plane" + std::to_string(k + 1)).c_str());
    os << buf;
  }
  os << "  all (RMS point-to-plane, mm)\n";
  for (const CalibrationIteration& it : r.iterations) {
    std::snprintf(buf, sizeof(buf), "%9d", it.iteration);
    os << buf;
    for (double rms : it.plane_rms_m) {
      std::snprintf(buf, sizeof(buf), " %8.4f", rms * 1e3);
      os << buf;
    }
    std::snprintf(buf, sizeof(buf), "  %8.4f\n", it.rms_m * 1e3);
    os << buf;
  }
  return os.str();
}

Status writeConvergencePlot(const ProfilometerCalibrationResult& r, const std::string& path) {
  if (r.iterations.empty()) return Error{"no iterations to plot"};
  const int width = 800, height = 500, left = 80, right = 30, top = 40, bottom = 60;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  double max_mm = 0.0;
  for (const auto& it : r.iterations) {
    for (double v : it.plane_rms_m) max_mm = std::max(max_mm, v * 1e3);
  }
  max_mm = std::max(max_mm * 1.05, 1e-3);
  const int n = static_cast<int>(r.iterations.size());
  auto px = [&](int i, double mm) {
    const double x = left + (width - left - right) * (n > 1 ? static_cast<double>(i) / (n - 1) : 0.5);
    const double y = height - bottom - (height - top - bottom) * mm / max_mm;
    return cv::Point(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)));
  };
  cv::line(img, {left, height - bottom}, {width - right, height - bottom}, cv::Scalar(0, 0, 0), 1);
  cv::line(img, {left, top}, {left, height - bottom}, cv::Scalar(0, 0, 0), 1);
  for (int tick = 0; tick <= 5; ++tick) {
    const double mm = max_mm * tick / 5.0;
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.2f", mm);
    cv::putText(img, buf, {10, px(0, mm).y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1);
  }
  for (int i = 0; i < n; ++i) {
    cv::putText(img, std::to_string(r.iterations[i].iteration), {px(i, 0).x - 5, height - bottom + 20},
                cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1);
  }
  for (int k = 0; k < r.planes; ++k) {
    const cv::Scalar colour(static_cast<int>(60 + 150.0 * k / std::max(1, r.planes - 1)), 140,
                            static_cast<int>(210 - 150.0 * k / std::max(1, r.planes - 1)));
    for (int i = 1; i < n; ++i) {
      cv::line(img, px(i - 1, r.iterations[i - 1].plane_rms_m[k] * 1e3), px(i, r.iterations[i].plane_rms_m[k] * 1e3),
               colour, 1, cv::LINE_AA);
    }
  }
  for (int i = 0; i < n; ++i) {
    if (i > 0) {
      cv::line(img, px(i - 1, r.iterations[i - 1].rms_m * 1e3), px(i, r.iterations[i].rms_m * 1e3), cv::Scalar(0, 0, 0),
               3, cv::LINE_AA);
    }
    cv::circle(img, px(i, r.iterations[i].rms_m * 1e3), 4, cv::Scalar(0, 0, 0), cv::FILLED);
  }
  char title[160];
  std::snprintf(title, sizeof(title), "Profilometer hand-eye: RMS point-to-plane (mm), %d planes, final %.3f mm",
                r.planes, r.iterations.back().rms_m * 1e3);
  cv::putText(img, title, {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "iteration (thin: each plane, thick: all)", {left + 150, height - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (!cv::imwrite(path, img)) return Error{path + ": cannot write the plot"};
  return Status::Ok();
}

}  // namespace leaf_probe
