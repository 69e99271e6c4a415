#include "leaf_probe/sim/motion_audit.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "leaf_probe/calibration/calibration_files.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/robot/urdf_frames.h"
#include "leaf_probe/sim/probe_scoring.h"

namespace leaf_probe {

namespace {

constexpr double kNameRadiusM = 0.01;  // how far from a contact point the labelled surface is looked for
constexpr int kMaxRefinements = 12;

std::string formatPoint(const Eigen::Vector3d& p) {
  char buffer[96];
  std::snprintf(buffer, sizeof(buffer), "(%.3f, %.3f, %.3f)", p.x(), p.y(), p.z());
  return buffer;
}

/// Reference points and box corners of q: the points whose motion the step bound limits.
void trackedPoints(const ArmModel& arm, const JointVector& q, std::vector<Obb>& boxes,
                   std::vector<Eigen::Vector3d>& out) {
  out.clear();
  for (const Eigen::Vector3d& p : arm.referencePoints(q)) out.push_back(p);
  arm.boxesInBase(q, boxes);
  for (const Obb& b : boxes) {
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d s((c & 1) ? 1.0 : -1.0, (c & 2) ? 1.0 : -1.0, (c & 4) ? 1.0 : -1.0);
      out.push_back(b.center + b.axes * s.cwiseProduct(b.half_extents_m));
    }
  }
}

double largestMove(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double worst = 0.0;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) worst = std::max(worst, (a[i] - b[i]).norm());
  return worst;
}

}  // namespace

std::vector<Eigen::Vector3d> sampleSurfaces(const TriangleMesh& mesh, double spacing_m) {
  std::vector<Eigen::Vector3d> points;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3d a = mesh.vertices[tri[0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[tri[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[tri[2]].cast<double>();
    const double longest = std::max({(b - a).norm(), (c - a).norm(), (c - b).norm()});
    const int n = std::max(1, static_cast<int>(std::ceil(longest / spacing_m)));
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j <= n - i; ++j) {
        points.push_back(a + (b - a) * (static_cast<double>(i) / n) + (c - a) * (static_cast<double>(j) / n));
      }
    }
  }
  return points;
}

TrueSurfaces::TrueSurfaces(std::vector<Eigen::Vector3d> samples, std::unique_ptr<GroundTruth> all)
    : samples_(std::move(samples)), points_(samples_), all_(std::move(all)) {}

Result<std::unique_ptr<TrueSurfaces>> TrueSurfaces::create(const Scene& scene, double spacing_m) {
  if (!(spacing_m > 0.0)) return Error{"surface spacing must be positive"};
  auto all = GroundTruth::create(scene, true);
  if (!all) return Error{"ground truth: " + all.error()};
  return std::unique_ptr<TrueSurfaces>(new TrueSurfaces(sampleSurfaces(scene.mesh, spacing_m), std::move(*all)));
}

std::string TrueSurfaces::describeContact(const ArmModel& arm, const JointVector& q,
                                          const std::vector<std::string>& box_names) const {
  std::vector<Obb> boxes;
  arm.boxesInBase(q, boxes);
  for (size_t b = 0; b < boxes.size(); ++b) {
    if (!points_.anyInside(boxes[b])) continue;
    const std::string box =
        b < box_names.size() ? "the box of " + box_names[b] + " (DH frame " + std::to_string(arm.boxes()[b].frame) + ")"
                             : "the box on DH frame " + std::to_string(arm.boxes()[b].frame);
    for (const Eigen::Vector3d& p : samples_) {
      if (!boxes[b].contains(p)) continue;
      const SurfaceQuery hit = all_->closest(p, kNameRadiusM);
      return box + " touches " + (hit.found ? all_->labels()[hit.label].name : std::string("?")) + " at " +
             formatPoint(p);
    }
    return box + " touches the scene";
  }
  return "";
}

Result<std::unique_ptr<CollisionModelArm>> trueArmModel(const std::string& urdf_xml, const WorldConfig& world,
                                                        const JointLimits& limits) {
  SensingUnitFrames truth;
  truth.T_flange_kinect = world.T_flange_kinect;
  truth.T_flange_profilometer = world.T_flange_profilometer;
  truth.tip_in_flange_m = world.tip_in_flange_m;
  auto urdf = urdfWithCalibration(urdf_xml, truth);
  if (!urdf) return Error{"true robot geometry: " + urdf.error()};
  auto model = CollisionModel::fromUrdfString(*urdf);
  if (!model) return Error{"true robot geometry: " + model.error()};
  return std::make_unique<CollisionModelArm>(std::move(*model), *urdf, limits);
}

Result<MotionAuditorConfig> loadMotionAuditorConfig(const YAML::Node& node, const std::string& file) {
  MotionAuditorConfig c;
  YamlReader r(node, file, "sim_auditor");
  r.read("max_step_m", c.max_step_m, 1e-4, 0.05);
  r.read("surface_spacing_m", c.surface_spacing_m, 5e-4, 0.05);
  r.read("standstill_rad_s", c.standstill_rad_s, 1e-6, 1.0);
  r.read("standstill_s", c.standstill_s, 0.0, 10.0);
  r.read("history_s", c.history_s, 1.0, 3600.0);
  r.read("max_contacts", c.max_contacts, 0, 100000);
  if (auto s = r.finish(); !s) return Error{s.error()};
  return c;
}

MotionAuditor::MotionAuditor(const MotionAuditorConfig& config, const CollisionModelArm& arm,
                             const TrueSurfaces& surfaces, const GroundTruth& leaves, const WorldConfig& world)
    : config_(config), arm_(arm), surfaces_(&surfaces), leaves_(&leaves), world_(world), validator_(arm) {
  for (const LinkBox& box : arm.model().movingBoxes()) box_names_.push_back(box.name);
}

void MotionAuditor::setScene(const TrueSurfaces& surfaces, const GroundTruth& leaves) {
  surfaces_ = &surfaces;
  leaves_ = &leaves;
}

void MotionAuditor::resetCounts() {
  report_ = MotionAuditReport{};
  moving_ = false;
  motion_touched_ = false;
  still_s_ = 0.0;
}

void MotionAuditor::check(const JointVector& a, const JointVector& b, double t_s) {
  std::vector<Obb> boxes;
  std::vector<Eigen::Vector3d> prev, next;
  trackedPoints(arm_, a, boxes, prev);
  trackedPoints(arm_, b, boxes, next);
  // Steps from the endpoint displacement, doubled until every interpolated step is short enough.
  int m = std::max(1, static_cast<int>(std::ceil(largestMove(prev, next) / config_.max_step_m)));
  double worst = 0.0;
  for (int attempt = 0; attempt < kMaxRefinements; ++attempt) {
    worst = 0.0;
    trackedPoints(arm_, a, boxes, prev);
    for (int i = 1; i <= m; ++i) {
      trackedPoints(arm_, a + (b - a) * (static_cast<double>(i) / m), boxes, next);
      worst = std::max(worst, largestMove(prev, next));
      std::swap(prev, next);
    }
    if (worst <= config_.max_step_m) break;
    m *= 2;
  }
  report_.max_step_m = std::max(report_.max_step_m, worst);
  for (int i = 1; i <= m; ++i) {
    const JointVector q = a + (b - a) * (static_cast<double>(i) / m);
    ++report_.samples;
    arm_.boxesInBase(q, boxes);
    bool scene = false;
    for (const Obb& box : boxes) scene = scene || surfaces_->points().anyInside(box);
    const bool self = !scene && arm_.inSelfCollision(q);
    if (!scene && !self) continue;
    ++report_.contact_samples;
    if (motion_touched_) continue;
    motion_touched_ = true;
    ++report_.colliding_motions;
    if (report_.contacts.size() >= static_cast<size_t>(config_.max_contacts)) continue;
    AuditContact contact;
    contact.motion = report_.motions;
    contact.time_s = t_s;
    contact.detail =
        scene ? surfaces_->describeContact(arm_, q, box_names_) : "self-collision: " + arm_.describeSelfCollision(q);
    report_.contacts.push_back(contact);
  }
}

void MotionAuditor::addSample(double t_s, const JointVector& q) {
  if (!q.allFinite() || !std::isfinite(t_s)) return;
  if (++report_.true_samples == 1) report_.first_s = t_s;  // the first since the counts started
  if (history_.empty() || t_s < history_.back().first) {
    // The first sample, or a restarted clock: nothing to interpolate from.
    history_.clear();
    history_.emplace_back(t_s, q);
    report_.last_s = t_s;
    moving_ = false;
    return;
  }
  const auto [t_prev, q_prev] = history_.back();
  const double dt = t_s - t_prev;
  if (dt <= 0.0) return;
  const double speed = (q - q_prev).cwiseAbs().maxCoeff() / dt;
  if (speed > config_.standstill_rad_s) {
    if (!moving_) {
      moving_ = true;
      motion_touched_ = false;
      ++report_.motions;
    }
    still_s_ = 0.0;
    report_.max_gap_s = std::max(report_.max_gap_s, dt);
    check(q_prev, q, t_s);
  } else if (moving_) {
    still_s_ += dt;
    if (still_s_ >= config_.standstill_s) moving_ = false;
    check(q_prev, q, t_s);  // the last creep before standing still
  }
  history_.emplace_back(t_s, q);
  report_.last_s = t_s;
  while (!history_.empty() && t_s - history_.front().first > config_.history_s) history_.pop_front();
}

std::optional<JointVector> MotionAuditor::jointsAt(double t_s) const {
  if (history_.empty() || t_s < history_.front().first) return std::nullopt;
  if (t_s >= history_.back().first) {
    if (t_s - history_.back().first <= config_.standstill_s && !moving_) return history_.back().second;
    return std::nullopt;
  }
  const auto after = std::lower_bound(history_.begin(), history_.end(), t_s,
                                      [](const std::pair<double, JointVector>& s, double t) { return s.first < t; });
  if (after == history_.begin()) return after->second;
  const auto before = std::prev(after);
  const double span = after->first - before->first;
  const double f = span > 0.0 ? (t_s - before->first) / span : 1.0;
  return JointVector(before->second + f * (after->second - before->second));
}

Result<ProbeScore> MotionAuditor::scoreProbe(double t_s, const Eigen::Vector3d& target_m, const ProbeSpec& spec) const {
  const auto q = jointsAt(t_s);
  if (!q) {
    return Error{"no true joint sample around t = " + std::to_string(t_s) + " s (kept: " +
                 (history_.empty()
                      ? std::string("none")
                      : std::to_string(history_.front().first) + " .. " + std::to_string(history_.back().first)) +
                 ")"};
  }
  ProbeAttempt attempt;
  attempt.target_m = target_m;
  const Isometry T_base_flange = arm_.framesInBase(*q)[kNumFrames - 1];
  scoreAgainstGroundTruth(attempt, T_base_flange, world_.tip_in_flange_m, spec, *leaves_);
  if (!attempt.position_error_m || !attempt.angle_error_deg) {
    return Error{"the target " + formatPoint(target_m) + " is not on a true leaf"};
  }
  return ProbeScore{*attempt.position_error_m, *attempt.angle_error_deg};
}

}  // namespace leaf_probe
