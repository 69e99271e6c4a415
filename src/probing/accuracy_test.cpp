#include "leaf_probe/probing/accuracy_test.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <random>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "leaf_probe/common/format.h"
#include "leaf_probe/common/json.h"
#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {

namespace {

constexpr double kDegToRad = M_PI / 180.0;
constexpr double kNominalSpacingM = 0.001;  // the scan's voxel grid: a face of area A has about A / spacing^2 points
constexpr double kBlockSampleSpacingM = 0.005;
// Paper, section "Robotic probing accuracy": 1.5 +- 0.20 mm and 0.84 +- 0.18 deg (95% CI) over all orientations.
constexpr double kPaperPositionMm = 1.5;
constexpr double kPaperPositionCiMm = 0.20;
constexpr double kPaperAngleDeg = 0.84;
constexpr double kPaperAngleCiDeg = 0.18;

Json meanCiJson(const MeanCi& m) { return Json{{"mean", jsonNumber(m.mean)}, {"ci95", jsonNumber(m.ci95)}}; }

/// Least-squares plane through `points`: centroid and unit normal (smallest principal axis), RMS distance.
void fitPlane(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d& centroid, Eigen::Vector3d& normal,
              double& rms) {
  centroid.setZero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : points) C += (p - centroid) * (p - centroid).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);
  normal = eig.eigenvectors().col(0).normalized();
  rms = std::sqrt(std::max(0.0, eig.eigenvalues()(0)) / static_cast<double>(points.size()));
}

double quantile(std::vector<double> v, double q) {
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::floor(q * static_cast<double>(v.size() - 1))));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

std::string AccuracyOrientation::name() const {
  std::ostringstream os;
  os << axis;
  if (angle_deg > 0) os << '+';
  os << std::lround(angle_deg);
  return os.str();
}

AccuracyTestConfig::AccuracyTestConfig() {
  for (char axis : {'x', 'y'}) {
    for (double a : {0.0, 30.0, -30.0, 60.0, -60.0}) orientations.push_back({axis, a});
  }
}

Result<AccuracyOrientation> parseOrientation(const std::string& text) {
  if (text.size() < 2 || (text[0] != 'x' && text[0] != 'y')) {
    return Error{"orientation '" + text + "': expected x or y and an angle in degrees, e.g. x+30, y-60, x0"};
  }
  AccuracyOrientation o;
  o.axis = text[0];
  try {
    size_t used = 0;
    o.angle_deg = std::stod(text.substr(1), &used);
    if (used != text.size() - 1) throw std::invalid_argument(text);
  } catch (const std::exception&) {
    return Error{"orientation '" + text + "': the angle is not a number"};
  }
  if (std::abs(o.angle_deg) > 80.0) return Error{"orientation '" + text + "': the angle must lie within +-80 deg"};
  return o;
}

Result<AccuracyTestConfig> loadAccuracyTestConfig(const YAML::Node& node, const std::string& file) {
  AccuracyTestConfig c;
  YamlReader r(node, file, "accuracy");
  r.read("face_size_m", c.face_size_m, 0.01, 0.5);
  r.read("block_thickness_m", c.block_thickness_m, 0.001, 0.5);
  std::array<double, 3> centre{c.face_centre_m.x(), c.face_centre_m.y(), c.face_centre_m.z()};
  r.read("face_centre_m", centre);
  c.face_centre_m = Eigen::Vector3d(centre[0], centre[1], centre[2]);
  if (r.has("orientations")) {
    const YAML::Node list = r.raw("orientations");
    if (!list.IsSequence() || list.size() == 0) {
      r.fail("orientations", "expected a list such as [x0, x+30, y-60]");
    } else {
      c.orientations.clear();
      for (const auto& item : list) {
        auto o = parseOrientation(item.as<std::string>());
        if (!o) {
          r.fail("orientations", o.error());
        } else {
          c.orientations.push_back(*o);
        }
      }
    }
  }
  r.read("repeats", c.repeats, 1, 100);
  r.read("probe", c.probe);
  r.read("scan_range_m", c.scan_range_m, 0.155, 0.445);
  r.read("scan_margin_m", c.scan_margin_m, 0.0, 0.2);
  r.read("crop_margin_m", c.crop_margin_m, 0.0, 0.2);
  r.read("plane_inlier_m", c.plane_inlier_m, 1e-5, 0.01);
  r.read("ransac_iterations", c.ransac_iterations, 1, 100000);
  r.read("max_normal_deviation_deg", c.max_normal_deviation_deg, 0.1, 90.0);
  r.read("edge_quantile", c.edge_quantile, 0.0, 0.2);
  r.read("min_face_fraction", c.min_face_fraction, 0.0, 1.0);
  r.read("seed", c.seed);
  if (auto status = r.finish(); !status) return Error{status.error()};
  return c;
}

Isometry nominalFacePose(const AccuracyTestConfig& config, const AccuracyOrientation& orientation) {
  Isometry T = Isometry::Identity();
  T.linear() = Eigen::AngleAxisd(orientation.angle_deg * kDegToRad,
                                 orientation.axis == 'x' ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
                   .toRotationMatrix();
  T.translation() = config.face_centre_m;
  return T;
}

Result<FaceEstimate> extractFace(const std::vector<Eigen::Vector3f>& points_f, const Isometry& T_base_face_nominal,
                                 const AccuracyTestConfig& config) {
  FaceEstimate face;
  face.points = points_f.size();
  const double area_points = config.face_size_m * config.face_size_m / (kNominalSpacingM * kNominalSpacingM);
  const size_t needed = static_cast<size_t>(config.min_face_fraction * area_points);
  if (points_f.size() < std::max<size_t>(3, needed)) {
    return Error{"the scan has " + std::to_string(points_f.size()) + " points near the face, " +
                 std::to_string(needed) + " needed"};
  }
  std::vector<Eigen::Vector3d> points;
  points.reserve(points_f.size());
  for (const auto& p : points_f) points.push_back(p.cast<double>());
  const Eigen::Vector3d n0 = T_base_face_nominal.linear().col(2);
  const double min_cos = std::cos(config.max_normal_deviation_deg * kDegToRad);

  // RANSAC over planes within the allowed deviation from the nominal normal; most inliers wins.
  std::mt19937 rng(config.seed);
  std::uniform_int_distribution<size_t> pick(0, points.size() - 1);
  // Hypotheses are counted on at most kRansacSamples points; the refinement uses every point.
  constexpr size_t kRansacSamples = 20000;
  const size_t stride = std::max<size_t>(1, points.size() / kRansacSamples);
  size_t best_count = 0;
  Eigen::Vector3d best_n = n0, best_p = points.front();
  for (int it = 0; it < config.ransac_iterations; ++it) {
    const Eigen::Vector3d& a = points[pick(rng)];
    const Eigen::Vector3d& b = points[pick(rng)];
    const Eigen::Vector3d& c = points[pick(rng)];
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-9) continue;
    n.normalize();
    if (n.dot(n0) < 0) n = -n;
    if (n.dot(n0) < min_cos) continue;
    size_t count = 0;
    for (size_t i = 0; i < points.size(); i += stride)
      count += std::abs((points[i] - a).dot(n)) <= config.plane_inlier_m;
    if (count > best_count) {
      best_count = count;
      best_n = n;
      best_p = a;
    }
  }
  if (best_count * stride < std::max<size_t>(3, needed)) {
    return Error{"no plane within " + formatFixedOrDash(config.max_normal_deviation_deg, 0) +
                 " deg of the nominal face holds " + std::to_string(needed) + " of the " +
                 std::to_string(points.size()) + " scan points (best " + std::to_string(best_count * stride) + ")"};
  }
  // Least squares on the inliers, twice (the refined plane may gather a few more).
  Eigen::Vector3d centre = best_p, normal = best_n;
  std::vector<Eigen::Vector3d> inliers;
  double rms = 0.0;
  for (int pass = 0; pass < 2; ++pass) {
    inliers.clear();
    for (const auto& p : points) {
      if (std::abs((p - centre).dot(normal)) <= config.plane_inlier_m) inliers.push_back(p);
    }
    if (inliers.size() < 3) return Error{"the plane lost its inliers"};
    fitPlane(inliers, centre, normal, rms);
    if (normal.dot(n0) < 0) normal = -normal;
  }
  // Edges along the nominal edge directions, in the fitted plane.
  Eigen::Vector3d u = T_base_face_nominal.linear().col(0);
  u = (u - u.dot(normal) * normal).normalized();
  const Eigen::Vector3d v = normal.cross(u);
  std::vector<double> su, sv;
  su.reserve(inliers.size());
  sv.reserve(inliers.size());
  for (const auto& p : inliers) {
    su.push_back((p - centre).dot(u));
    sv.push_back((p - centre).dot(v));
  }
  const double q = config.edge_quantile;
  const double u_lo = quantile(su, q), u_hi = quantile(su, 1.0 - q);
  const double v_lo = quantile(sv, q), v_hi = quantile(sv, 1.0 - q);
  face.centroid = centre + 0.5 * (u_lo + u_hi) * u + 0.5 * (v_lo + v_hi) * v;
  face.normal = normal;
  face.inliers = inliers.size();
  face.rms_m = rms;
  face.size_m = Eigen::Vector2d(u_hi - u_lo, v_hi - v_lo);
  return face;
}

ProbeErrors scoreProbe(const ProbeTruth& probe, const FaceTruth& face, double standoff_m) {
  ProbeErrors e;
  const Eigen::Vector3d n = face.normal.normalized();
  e.position_m = (probe.tip_m - (face.centroid_m + standoff_m * n)).norm();
  const double c = std::clamp(probe.axis.normalized().dot(-n), -1.0, 1.0);
  e.angle_deg = std::acos(c) / kDegToRad;
  return e;
}

double studentT95(size_t dof) {
  static const double kTable[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                                  2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
                                  2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  constexpr size_t kTableSize = sizeof(kTable) / sizeof(kTable[0]);
  if (dof == 0) return std::numeric_limits<double>::quiet_NaN();
  if (dof <= kTableSize) return kTable[dof - 1];
  if (dof <= 60) return 2.000;
  if (dof <= 120) return 1.980;
  return 1.960;
}

MeanCi meanCi95(const std::vector<double>& values) {
  MeanCi m;
  m.n = values.size();
  if (values.empty()) {
    m.mean = m.ci95 = std::numeric_limits<double>::quiet_NaN();
    return m;
  }
  double sum = 0.0;
  for (double v : values) sum += v;
  m.mean = sum / static_cast<double>(values.size());
  if (values.size() < 2) {
    m.ci95 = std::numeric_limits<double>::quiet_NaN();
    return m;
  }
  double ss = 0.0;
  for (double v : values) ss += (v - m.mean) * (v - m.mean);
  const double sd = std::sqrt(ss / static_cast<double>(values.size() - 1));
  m.ci95 = studentT95(values.size() - 1) * sd / std::sqrt(static_cast<double>(values.size()));
  return m;
}

void summarizeAccuracy(AccuracyReport& report) {
  std::vector<double> all_position, all_angle;
  for (OrientationResult& o : report.orientations) {
    std::vector<double> position, angle;
    o.probed = 0;
    for (const AccuracyTrial& t : o.trials) {
      if (t.ok()) ++o.probed;
      if (!t.ok() || !t.errors) continue;
      position.push_back(t.errors->position_m * 1e3);
      angle.push_back(t.errors->angle_deg);
    }
    o.position_mm = meanCi95(position);
    o.angle_deg = meanCi95(angle);
    all_position.insert(all_position.end(), position.begin(), position.end());
    all_angle.insert(all_angle.end(), angle.begin(), angle.end());
    if (o.error.empty() && o.probed == 0) {
      for (const AccuracyTrial& t : o.trials) {
        if (!t.ok()) {
          o.error = t.error;
          break;
        }
      }
    }
  }
  report.position_mm = meanCi95(all_position);
  report.angle_deg = meanCi95(all_angle);
}

std::string accuracyJson(const AccuracyReport& report, const Json& extra) {
  Json orientations = Json::array();
  for (const OrientationResult& o : report.orientations) {
    Json trials = Json::array();
    for (const AccuracyTrial& t : o.trials) {
      trials.push_back(
          {{"ok", t.ok()},
           {"position_error_mm", t.errors ? jsonNumber(t.errors->position_m * 1e3) : Json(nullptr)},
           {"angle_error_deg", t.errors ? jsonNumber(t.errors->angle_deg) : Json(nullptr)},
           {"face_centroid_error_mm", t.face_errors ? jsonNumber(t.face_errors->position_m * 1e3) : Json(nullptr)},
           {"face_normal_error_deg", t.face_errors ? jsonNumber(t.face_errors->angle_deg) : Json(nullptr)},
           {"true_face_centroid_m", t.truth ? jsonArray(t.truth->centroid_m) : Json(nullptr)},
           {"true_face_normal", t.truth ? jsonArray(t.truth->normal) : Json(nullptr)},
           {"face_inliers", t.face.inliers},
           {"face_rms_mm", jsonNumber(t.face.rms_m * 1e3)},
           {"seconds", jsonNumber(t.seconds)},
           {"error", t.ok() ? Json(nullptr) : Json(t.error)}});
    }
    orientations.push_back({{"axis", std::string(1, o.orientation.axis)},
                            {"angle_deg", jsonNumber(o.orientation.angle_deg)},
                            {"repeats", o.trials.size()},
                            {"position_error_mm", meanCiJson(o.position_mm)},
                            {"angle_error_deg", meanCiJson(o.angle_deg)},
                            {"probed", o.probed},
                            {"scored", o.position_mm.n},
                            {"error", o.error.empty() ? Json(nullptr) : Json(o.error)},
                            {"trials", std::move(trials)}});
  }
  Json j;
  j["orientations"] = std::move(orientations);
  j["overall"] = {{"position_error_mm", meanCiJson(report.position_mm)},
                  {"angle_error_deg", meanCiJson(report.angle_deg)}};
  j["paper"] = {{"position_error_mm", {{"mean", kPaperPositionMm}, {"ci95", kPaperPositionCiMm}}},
                {"angle_error_deg", {{"mean", kPaperAngleDeg}, {"ci95", kPaperAngleCiDeg}}}};
  if (extra.is_object()) {
    for (const auto& [key, value] : extra.items()) j[key] = value;
  }
  return jsonText(j) + "\n";
}

std::string formatAccuracyTable(const AccuracyReport& report) {
  std::ostringstream os;
  os << "Probing accuracy (paper Figure 13; mean +- 95% CI; paper on hardware overall: " << kPaperPositionMm << " +- "
     << formatFixedOrDash(kPaperPositionCiMm, 2) << " mm, " << kPaperAngleDeg << " +- "
     << formatFixedOrDash(kPaperAngleCiDeg, 2) << " deg)\n";
  os << "orientation  probed  position error (mm)  angle error (deg)\n";
  for (const OrientationResult& o : report.orientations) {
    os << std::left << std::setw(13) << o.orientation.name() << std::setw(8)
       << (std::to_string(o.probed) + "/" + std::to_string(o.trials.size()));
    if (o.position_mm.n == 0) {
      os << (o.error.empty() ? "not scored (no truth)" : "not probed: " + o.error) << "\n";
      continue;
    }
    os << std::setw(21)
       << (formatFixedOrDash(o.position_mm.mean, 3) + " +- " + formatFixedOrDash(o.position_mm.ci95, 3))
       << formatFixedOrDash(o.angle_deg.mean, 3) << " +- " << formatFixedOrDash(o.angle_deg.ci95, 3) << "\n";
  }
  os << std::left << std::setw(13) << "overall" << std::setw(8) << std::to_string(report.position_mm.n) << std::setw(21)
     << (formatFixedOrDash(report.position_mm.mean, 3) + " +- " + formatFixedOrDash(report.position_mm.ci95, 3))
     << formatFixedOrDash(report.angle_deg.mean, 3) << " +- " << formatFixedOrDash(report.angle_deg.ci95, 3) << "\n";
  os << std::left << std::setw(13) << "paper" << std::setw(8) << "" << std::setw(21)
     << (formatFixedOrDash(kPaperPositionMm, 2) + " +- " + formatFixedOrDash(kPaperPositionCiMm, 2))
     << formatFixedOrDash(kPaperAngleDeg, 2) << " +- " << formatFixedOrDash(kPaperAngleCiDeg, 2) << "\n";
  return os.str();
}

AccuracyRoutine::AccuracyRoutine(const AccuracyTestConfig& config, const ProbeJobConfig& job_config,
                                 const ProbeSpec& probe, ProbeJob& job)
    : config_(config), job_config_(job_config), probe_(probe), job_(job) {}

void AccuracyRoutine::sweepFor(const AccuracyOrientation& orientation, Isometry& T_base_scanner, SweepMotion& motion,
                               CropBox& crop) const {
  const Isometry T_face = nominalFacePose(config_, orientation);
  // The face's corners bound the sweep (along x) and the crop.
  const double h = 0.5 * config_.face_size_m;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  for (double a : {-h, h}) {
    for (double b : {-h, h}) {
      const Eigen::Vector3d corner = T_face * Eigen::Vector3d(a, b, 0.0);
      lo = lo.cwiseMin(corner);
      hi = hi.cwiseMax(corner);
    }
  }
  // Scanner looking down, its line (optical x) along base y, moving along base x (paper Fig. 11).
  T_base_scanner = Isometry::Identity();
  T_base_scanner.linear().col(0) = Eigen::Vector3d::UnitY();
  T_base_scanner.linear().col(2) = -Eigen::Vector3d::UnitZ();
  T_base_scanner.linear().col(1) = T_base_scanner.linear().col(2).cross(T_base_scanner.linear().col(0));
  T_base_scanner.translation() = Eigen::Vector3d(lo.x() - config_.scan_margin_m, config_.face_centre_m.y(),
                                                 config_.face_centre_m.z() + config_.scan_range_m);
  motion = SweepMotion{};
  motion.direction_base = Eigen::Vector3d::UnitX();
  motion.length_m = (hi.x() - lo.x()) + 2.0 * config_.scan_margin_m;
  motion.speed_mps = job_config_.scan_speed_mps;
  motion.accel_mps2 = motion.decel_mps2 = job_config_.scan_accel_mps2;
  crop.min_m = lo - Eigen::Vector3d::Constant(config_.crop_margin_m);
  crop.max_m = hi + Eigen::Vector3d::Constant(config_.crop_margin_m);
}

std::vector<Eigen::Vector3d> AccuracyRoutine::nominalBlockPoints(const AccuracyOrientation& orientation) const {
  const Isometry T_face = nominalFacePose(config_, orientation);
  const double h = 0.5 * config_.face_size_m, t = config_.block_thickness_m;
  const int n = std::max(2, static_cast<int>(std::ceil(config_.face_size_m / kBlockSampleSpacingM)));
  const int m = std::max(2, static_cast<int>(std::ceil(t / kBlockSampleSpacingM)));
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      const double a = -h + 2.0 * h * i / n, b = -h + 2.0 * h * j / n;
      for (int k = 0; k <= m; ++k) {
        const double z = -t * k / m;
        // Faces of the block only: top and bottom in full, the sides along their rims.
        if (k == 0 || k == m || i == 0 || i == n || j == 0 || j == n) out.push_back(T_face * Eigen::Vector3d(a, b, z));
      }
    }
  }
  return out;
}

AccuracyTrial AccuracyRoutine::runTrial(const AccuracyOrientation& orientation,
                                        const std::function<std::optional<ProbeTruth>()>& probe_truth,
                                        const std::optional<FaceTruth>& face_truth) {
  const auto started = std::chrono::steady_clock::now();
  AccuracyTrial trial;
  trial.truth = face_truth;
  auto finish = [&](std::string error) {
    trial.error = std::move(error);
    trial.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return trial;
  };
  job_.beginRoutine();
  // Until the scan has seen it, the block is where the operator put it, nominally.
  job_.setObstacles(nominalBlockPoints(orientation));
  Isometry T_base_scanner;
  SweepMotion motion;
  CropBox crop;
  sweepFor(orientation, T_base_scanner, motion, crop);
  auto scan = job_.sweepFrom(T_base_scanner, motion, crop);
  if (!scan) {
    (void)job_.goHome();
    return finish("scan: " + scan.error());
  }
  // The sweep comes on the job's 1 mm voxel grid (perception.yaml sweep_assembly.voxel_size_m).
  auto face = extractFace(scan->points, nominalFacePose(config_, orientation), config_);
  if (!face) {
    (void)job_.goHome();
    return finish("face: " + face.error());
  }
  trial.face = *face;
  if (face_truth) {
    ProbeErrors e;
    e.position_m = (face->centroid - face_truth->centroid_m).norm();
    e.angle_deg = std::acos(std::clamp(face->normal.dot(face_truth->normal.normalized()), -1.0, 1.0)) / kDegToRad;
    trial.face_errors = e;
  }
  std::vector<Eigen::Vector3d> obstacles;
  obstacles.reserve(scan->points.size());
  for (const auto& p : scan->points) obstacles.push_back(p.cast<double>());
  job_.setObstacles(obstacles);
  ProbeTarget target;
  target.position = face->centroid;
  target.normal = face->normal;
  target.rms_m = face->rms_m;
  trial.attempt = job_.probeTarget(target);
  if (trial.attempt.outcome != ProbeOutcome::kProbed) {
    (void)job_.goHome();
    return finish(std::string(toString(trial.attempt.outcome)) + ": " + trial.attempt.reason);
  }
  if (probe_truth && face_truth) {
    if (auto truth = probe_truth()) trial.errors = scoreProbe(*truth, *face_truth, probe_.standoff_m);
  }
  if (auto status = job_.goHome(); !status) return finish("return: " + status.error());
  return finish("");
}

}  // namespace leaf_probe
