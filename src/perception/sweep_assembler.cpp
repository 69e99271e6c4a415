#include "leaf_probe/perception/sweep_assembler.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <sstream>
#include <utility>

#include "leaf_probe/common/format.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/voxel_neighbours.h"

namespace leaf_probe {

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

bool finitePoint(const Eigen::Vector3f& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

bool finiteIsometry(const Isometry& T) { return T.matrix().allFinite(); }

}  // namespace

Result<SweepAssemblerConfig> loadSweepAssemblerConfig(const YAML::Node& node, const std::string& file) {
  SweepAssemblerConfig config;
  YamlReader r(node, file, "sweep_assembly");
  r.read("scan_rate_hz", config.scan_rate_hz, 1.0, 1e5);
  r.readEnum("placement", config.placement, {"speed_profile", "measured_poses"});
  r.readEnum("stamps", config.stamps, {"acquisition", "arrival"});
  r.read("min_range_m", config.min_range_m, 0.0, 10.0);
  r.read("max_range_m", config.max_range_m, 0.0, 10.0);
  r.read("voxel_size_m", config.voxel_size_m, 1e-5, 0.1);
  r.read("max_gap_periods", config.max_gap_periods, 1.0, 1000.0);
  r.read("max_pose_extrapolation_s", config.max_pose_extrapolation_s, 0.0, 1.0);
  r.read("coverage_gap_m", config.coverage_gap_m, 1e-5, 0.1);
  if (r.has("T_flange_scanner")) {
    YamlReader t = r.child("T_flange_scanner");
    std::array<double, 3> translation{0.0, 0.0, 0.0};
    std::array<double, 3> rpy{0.0, 0.0, 0.0};
    t.read("translation_m", translation);
    t.read("rpy_rad", rpy);
    config.T_flange_scanner = Isometry::Identity();
    config.T_flange_scanner.translation() = Eigen::Vector3d(translation[0], translation[1], translation[2]);
    config.T_flange_scanner.linear() =
        (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
  }
  if (config.min_range_m >= config.max_range_m) r.fail("min_range_m", "must be smaller than max_range_m");
  if (auto status = r.finish(); !status) return Error{status.error()};
  return config;
}

namespace {

struct Trapezoid {
  double v, t_a, t_d, t_end;
};

Trapezoid trapezoid(const SweepMotion& motion) {
  const double a = motion.accel_mps2;
  const double d = motion.decel_mps2;
  double v = motion.speed_mps;
  if (v * v / (2.0 * a) + v * v / (2.0 * d) > motion.length_m) {
    // Too short to reach the commanded speed: triangular profile with the peak speed that fits.
    v = std::sqrt(2.0 * motion.length_m * a * d / (a + d));
  }
  const double t_a = v / a;
  const double t_d = v > 0.0 ? t_a + (motion.length_m - v * v / (2.0 * a) - v * v / (2.0 * d)) / v : 0.0;
  return {v, t_a, t_d, t_d + v / d};
}

}  // namespace

double sweepDuration(const SweepMotion& motion) { return motion.length_m > 0.0 ? trapezoid(motion).t_end : 0.0; }

double sweepDisplacement(const SweepMotion& motion, double t_s) {
  if (t_s <= 0.0 || motion.length_m <= 0.0) return 0.0;
  const auto [v, t_a, t_d, t_end] = trapezoid(motion);
  const double a = motion.accel_mps2;
  const double d = motion.decel_mps2;
  if (t_s < t_a) return 0.5 * a * t_s * t_s;
  if (t_s <= t_d) return v * (t_s - 0.5 * t_a);
  if (t_s < t_end) {
    const double tau = t_s - t_d;
    // Eq. 1 writes the deceleration phase relative to t_d; the offset v * (t_d - t_a / 2) keeps s(t) continuous.
    return v * (t_d - 0.5 * t_a) + v * tau - 0.5 * d * tau * tau;
  }
  return motion.length_m;
}

Result<Isometry> interpolatePose(const std::vector<StampedPose>& poses, double stamp_s, double tolerance_s) {
  if (poses.empty()) return Error{"no measured flange poses"};
  if (stamp_s < poses.front().stamp_s - tolerance_s || stamp_s > poses.back().stamp_s + tolerance_s) {
    return Error{"stamp " + formatShort(stamp_s) + " s is outside the measured poses [" +
                 formatShort(poses.front().stamp_s) + ", " + formatShort(poses.back().stamp_s) + "] s"};
  }
  if (poses.size() == 1 || stamp_s <= poses.front().stamp_s) return poses.front().T_base_flange;
  if (stamp_s >= poses.back().stamp_s) return poses.back().T_base_flange;
  const auto upper = std::upper_bound(poses.begin(), poses.end(), stamp_s,
                                      [](double s, const StampedPose& p) { return s < p.stamp_s; });
  const StampedPose& p1 = *upper;
  const StampedPose& p0 = *(upper - 1);
  const double span = p1.stamp_s - p0.stamp_s;
  const double w = span > 0.0 ? (stamp_s - p0.stamp_s) / span : 0.0;
  Isometry T = Isometry::Identity();
  T.translation() = (1.0 - w) * p0.T_base_flange.translation() + w * p1.T_base_flange.translation();
  const Eigen::Quaterniond q0(p0.T_base_flange.rotation());
  const Eigen::Quaterniond q1(p1.T_base_flange.rotation());
  T.linear() = q0.slerp(w, q1).toRotationMatrix();
  return T;
}

SweepAssembler::SweepAssembler(SweepAssemblerConfig config) : config_(std::move(config)) {}

SweepPlacement SweepAssembler::placement() const {
  return config_.placement == "measured_poses" ? SweepPlacement::kMeasuredPoses : SweepPlacement::kSpeedProfile;
}

Status SweepAssembler::checkProfiles(const std::vector<ScanProfile>& profiles) const {
  if (profiles.empty()) return Error{"sweep assembly: the sweep has no profiles"};
  if (!finiteIsometry(config_.T_flange_scanner)) return Error{"sweep assembly: T_flange_scanner is not finite"};
  return Status::Ok();
}

namespace {

// A sensor's own stamps scatter by its jitter (0.2 ms against a 0.5 ms period: one line in twenty-five steps back a
// little). That is sorted without a word; only a line stamped well before the one received ahead of it (more than this
// many line periods) says that lines really arrived out of order.
constexpr double kStampJitterPeriods = 2.0;

// Sorts line order, drops duplicates and reports gaps and disorder. Returns the order in which to use profiles.
std::vector<size_t> orderProfiles(const std::vector<ScanProfile>& profiles, bool by_stamp, double period_s,
                                  double max_gap_periods, std::vector<std::string>& warnings, size_t& missing) {
  std::vector<size_t> order(profiles.size());
  std::iota(order.begin(), order.end(), 0);
  size_t backwards = 0;
  size_t disorder = 0;
  for (size_t i = 1; i < profiles.size(); ++i) {
    if (by_stamp ? profiles[i].stamp_s < profiles[i - 1].stamp_s
                 : profiles[i].line_index < profiles[i - 1].line_index) {
      ++backwards;
      if (!by_stamp || profiles[i].stamp_s < profiles[i - 1].stamp_s - kStampJitterPeriods * period_s) ++disorder;
    }
  }
  if (disorder > 0) {
    warnings.push_back(std::to_string(disorder) + " profile(s) arrived out of order (by " +
                       (by_stamp ? std::string("stamp") : std::string("line index")) + "); sorted");
  }
  if (backwards > 0) {
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return by_stamp ? profiles[a].stamp_s < profiles[b].stamp_s : profiles[a].line_index < profiles[b].line_index;
    });
  }
  std::vector<size_t> unique;
  unique.reserve(order.size());
  size_t duplicates = 0;
  missing = 0;
  size_t stamp_disorder = 0;
  for (size_t k = 0; k < order.size(); ++k) {
    const ScanProfile& p = profiles[order[k]];
    if (!unique.empty()) {
      const ScanProfile& prev = profiles[unique.back()];
      // By stamp, a duplicate is one message delivered twice: the same stamp and the same points. Two lines whose
      // jittered stamps merely meet (a double holds epoch seconds to ~0.2 us: at 2 kHz with 0.2 ms of jitter, about
      // one line in 7000) are both kept.
      const bool same =
          by_stamp ? p.stamp_s == prev.stamp_s && p.points == prev.points : p.line_index == prev.line_index;
      if (same) {
        ++duplicates;
        continue;
      }
      // Line indices count exactly. Stamps jitter (a driver stamping on receipt): a gap between two stamps says
      // little about one line, so the stamps' missing lines are counted over the whole sweep, below.
      if (!by_stamp) {
        const double gap_lines = static_cast<double>(p.line_index - prev.line_index);
        if (gap_lines > max_gap_periods) missing += static_cast<size_t>(std::llround(gap_lines)) - 1;
      }
      if (!by_stamp && p.stamp_s < prev.stamp_s) ++stamp_disorder;
    }
    unique.push_back(order[k]);
  }
  if (by_stamp && unique.size() > 1) {
    // The lines the sweep's time span holds minus those that came. The jitter moves only the two ends (up to a line
    // each, so two are tolerated), where counting gaps of more than max_gap_periods took every stretched interval for
    // a lost line (with 0.2 ms of jitter at 2 kHz about one in six).
    const double span_lines = (profiles[unique.back()].stamp_s - profiles[unique.front()].stamp_s) / period_s;
    const double expected = std::floor(span_lines + 0.5) + 1.0;
    const double lost = expected - static_cast<double>(unique.size());
    constexpr double kEndJitterLines = 2.0;
    if (std::isfinite(lost) && lost > kEndJitterLines) missing = static_cast<size_t>(lost);
  }
  if (duplicates > 0) warnings.push_back(std::to_string(duplicates) + " duplicate profile(s) dropped");
  if (missing > 0) {
    warnings.push_back("about " + std::to_string(missing) +
                       " line(s) missing from the sweep; the cloud has gaps where they were");
  }
  if (stamp_disorder > 0) {
    warnings.push_back(std::to_string(stamp_disorder) +
                       " profile stamp(s) decrease while line indices increase; placed by line index (Eq. 1)");
  }
  return unique;
}

// Collects the scanner origins of the placed lines, in sweep order, into runs without a gap wider than max_gap_m.
class CoverageBuilder {
 public:
  explicit CoverageBuilder(double max_gap_m) : max_gap_m_(max_gap_m) {}
  void add(const Eigen::Vector3d& origin_m) {
    if (stretches_.empty() || (origin_m - stretches_.back().to_m).norm() > max_gap_m_) {
      stretches_.push_back({origin_m, origin_m});
    } else {
      stretches_.back().to_m = origin_m;
    }
  }
  std::vector<CoveredStretch> take() { return std::move(stretches_); }

 private:
  double max_gap_m_;
  std::vector<CoveredStretch> stretches_;
};

}  // namespace

Result<AssembledSweep> SweepAssembler::assemble(const std::vector<ScanProfile>& profiles, const SweepMotion& motion,
                                                const CropBox& crop) const {
  if (auto status = checkProfiles(profiles); !status) return Error{status.error()};
  const bool motion_ok = std::isfinite(motion.length_m) && motion.length_m >= 0.0 && motion.speed_mps > 0.0 &&
                         motion.accel_mps2 > 0.0 && motion.decel_mps2 > 0.0 && std::isfinite(motion.speed_mps) &&
                         std::isfinite(motion.accel_mps2) && std::isfinite(motion.decel_mps2) &&
                         motion.direction_base.allFinite() && motion.direction_base.norm() > 1e-9 &&
                         finiteIsometry(motion.T_base_flange_start);
  if (!motion_ok) {
    return Error{
        "sweep assembly: invalid sweep motion (need finite length >= 0, speed, acceleration and "
        "deceleration > 0, a non-zero direction and a finite start pose)"};
  }
  const double period_s = 1.0 / config_.scan_rate_hz;
  std::vector<std::string> warnings;
  size_t missing = 0;
  const std::vector<size_t> order =
      orderProfiles(profiles, false, period_s, config_.max_gap_periods, warnings, missing);
  const Eigen::Vector3d direction = motion.direction_base.normalized();
  const int64_t first_index = profiles[order.front()].line_index;
  if (first_index != 0) {
    warnings.push_back("the first profile has line index " + std::to_string(first_index) +
                       "; Eq. 1 assumes line 0 was taken when the motion started");
  }
  const double t_end = sweepDuration(motion);
  size_t after_end = 0;
  CoverageBuilder coverage(config_.coverage_gap_m);
  auto raw = std::make_shared<Cloud>();
  raw->reserve(order.size() * (profiles[order.front()].points.size() + 1));
  for (size_t idx : order) {
    const ScanProfile& profile = profiles[idx];
    // t = (n - 1) / f, plus the calibrated start delay
    const double t = static_cast<double>(profile.line_index) * period_s + config_.time_offset_s;
    if (t > t_end + period_s) ++after_end;
    Isometry T_base_flange = motion.T_base_flange_start;
    T_base_flange.pretranslate(sweepDisplacement(motion, t) * direction);
    const Isometry T_base_scanner_d = T_base_flange * config_.T_flange_scanner;
    coverage.add(T_base_scanner_d.translation());
    const Eigen::Isometry3f T_base_scanner = T_base_scanner_d.cast<float>();
    for (const Eigen::Vector3f& q : profile.points) {
      if (!finitePoint(q) || q.z() < config_.min_range_m || q.z() > config_.max_range_m) continue;
      const Eigen::Vector3f p = T_base_scanner * q;
      if (crop.contains(p)) raw->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
  }
  if (after_end > 0) {
    warnings.push_back(std::to_string(after_end) +
                       " profile(s) were taken after the sweep should have ended; they lie on the end pose");
  }
  return finish(raw, order.size(), missing, coverage.take(), std::move(warnings));
}

Result<AssembledSweep> SweepAssembler::assemble(const std::vector<ScanProfile>& profiles,
                                                const std::vector<StampedPose>& poses, const CropBox& crop) const {
  if (auto status = checkProfiles(profiles); !status) return Error{status.error()};
  if (poses.empty()) return Error{"sweep assembly: measured_poses placement needs flange poses, got none"};
  std::vector<std::string> warnings;
  std::vector<StampedPose> sorted_poses = poses;
  const double period_s = 1.0 / config_.scan_rate_hz;
  if (!std::is_sorted(sorted_poses.begin(), sorted_poses.end(),
                      [](const StampedPose& a, const StampedPose& b) { return a.stamp_s < b.stamp_s; })) {
    // Poses looked up at each line's stamp scatter as those stamps do (orderProfiles): only a larger step back is news.
    for (size_t i = 1; i < sorted_poses.size(); ++i) {
      if (sorted_poses[i].stamp_s < sorted_poses[i - 1].stamp_s - kStampJitterPeriods * period_s) {
        warnings.push_back("measured flange poses were out of order; sorted by stamp");
        break;
      }
    }
    std::stable_sort(sorted_poses.begin(), sorted_poses.end(),
                     [](const StampedPose& a, const StampedPose& b) { return a.stamp_s < b.stamp_s; });
  }
  for (const auto& p : sorted_poses) {
    if (!std::isfinite(p.stamp_s) || !finiteIsometry(p.T_base_flange)) {
      return Error{"sweep assembly: a measured flange pose is not finite"};
    }
  }
  size_t missing = 0;
  const std::vector<size_t> order = orderProfiles(profiles, true, period_s, config_.max_gap_periods, warnings, missing);
  size_t outside = 0;
  size_t used = 0;
  CoverageBuilder coverage(config_.coverage_gap_m);
  auto raw = std::make_shared<Cloud>();
  raw->reserve(order.size() * (profiles[order.front()].points.size() + 1));
  for (size_t idx : order) {
    const ScanProfile& profile = profiles[idx];
    auto T_base_flange =
        interpolatePose(sorted_poses, profile.stamp_s + config_.time_offset_s, config_.max_pose_extrapolation_s);
    if (!T_base_flange || !std::isfinite(profile.stamp_s)) {
      ++outside;
      continue;
    }
    ++used;
    const Isometry T_base_scanner_d = *T_base_flange * config_.T_flange_scanner;
    coverage.add(T_base_scanner_d.translation());
    const Eigen::Isometry3f T_base_scanner = T_base_scanner_d.cast<float>();
    for (const Eigen::Vector3f& q : profile.points) {
      if (!finitePoint(q) || q.z() < config_.min_range_m || q.z() > config_.max_range_m) continue;
      const Eigen::Vector3f p = T_base_scanner * q;
      if (crop.contains(p)) raw->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
  }
  if (outside > 0) {
    warnings.push_back(std::to_string(outside) + " profile(s) fall outside the measured pose interval [" +
                       formatShort(sorted_poses.front().stamp_s) + ", " + formatShort(sorted_poses.back().stamp_s) +
                       "] s and were dropped");
  }
  if (used == 0) return Error{"sweep assembly: no profile lies within the measured pose interval"};
  return finish(raw, used, missing, coverage.take(), std::move(warnings));
}

Result<AssembledSweep> SweepAssembler::finish(Cloud::Ptr raw, size_t lines, size_t missing,
                                              std::vector<CoveredStretch> covered,
                                              std::vector<std::string> warnings) const {
  AssembledSweep result;
  result.lines_used = lines;
  result.missing_lines = missing;
  result.raw_points = raw->size();
  result.covered = std::move(covered);
  result.warnings = std::move(warnings);
  if (raw->empty()) {
    // The lines arrived and saw nothing there: observed free space, not a failure (a pass over a gap between leaves).
    result.warnings.push_back(
        "no valid point in " + std::to_string(lines) + " profile(s) (all invalid, out of the scanner range [" +
        formatShort(config_.min_range_m) + ", " + formatShort(config_.max_range_m) + "] m, or outside the crop box)");
    result.cloud = std::move(raw);
    return result;
  }
  auto voxelised = voxelGridSafe(*raw, config_.voxel_size_m);
  if (!voxelised) return Error{"sweep assembly: " + voxelised.error()};
  result.cloud = std::move(*voxelised);
  return result;
}

}  // namespace leaf_probe
