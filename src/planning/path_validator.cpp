#include "leaf_probe/planning/path_validator.h"

#include <cmath>

namespace leaf_probe {

void PathValidator::trackedPoints(const JointVector& q, std::vector<Eigen::Vector3d>& out) const {
  out.clear();
  for (const Eigen::Vector3d& p : arm_->referencePoints(q)) out.push_back(p);
  std::vector<Obb> boxes;
  arm_->boxesInBase(q, boxes);
  for (const Obb& b : boxes) {
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d s((c & 1) ? 1.0 : -1.0, (c & 2) ? 1.0 : -1.0, (c & 4) ? 1.0 : -1.0);
      out.push_back(b.center + b.axes * s.cwiseProduct(b.half_extents_m));
    }
  }
}

ValidationReport PathValidator::validate(const std::vector<JointVector>& path, const ObstaclePoints& obstacles) const {
  ValidationReport report;
  std::vector<Obb> boxes;
  std::vector<Eigen::Vector3d> prev_pts, pts;
  auto check = [&](const JointVector& q) {
    ++report.samples;
    arm_->boxesInBase(q, boxes);
    bool hit = false;
    for (const Obb& b : boxes) hit = hit || obstacles.anyInside(b);
    report.obstacle_collisions += hit;
    if (hit && !report.first_obstacle_collision) report.first_obstacle_collision = q;
    report.self_collisions += arm_->inSelfCollision(q);
  };
  if (path.empty()) return report;
  check(path.front());
  for (size_t s = 0; s + 1 < path.size(); ++s) {
    const JointVector& a = path[s];
    const JointVector& b = path[s + 1];
    // Choose the sample count from the endpoint displacement, then double it until every step is short enough.
    trackedPoints(a, prev_pts);
    trackedPoints(b, pts);
    double chord = 0.0;
    for (size_t i = 0; i < pts.size(); ++i) chord = std::max(chord, (pts[i] - prev_pts[i]).norm());
    int m = std::max(1, static_cast<int>(std::ceil(chord / max_step_m_)));
    for (int attempt = 0; attempt < 12; ++attempt) {
      double worst = 0.0;
      trackedPoints(a, prev_pts);
      for (int i = 1; i <= m; ++i) {
        trackedPoints(a + (b - a) * (static_cast<double>(i) / m), pts);
        for (size_t p = 0; p < pts.size(); ++p) worst = std::max(worst, (pts[p] - prev_pts[p]).norm());
        std::swap(pts, prev_pts);
      }
      if (worst <= max_step_m_) {
        report.max_step_m = std::max(report.max_step_m, worst);
        break;
      }
      m *= 2;
    }
    for (int i = 1; i <= m; ++i) check(a + (b - a) * (static_cast<double>(i) / m));
  }
  return report;
}

double pointTravel(const ArmModel& arm, const std::vector<JointVector>& path, int frame,
                   const Eigen::Vector3d& point_in_frame, int samples_per_segment) {
  double length = 0.0;
  if (path.empty() || frame < 1 || frame > kNumFrames) return length;
  auto at = [&](const JointVector& q) { return arm.framesInBase(q)[static_cast<size_t>(frame - 1)] * point_in_frame; };
  Eigen::Vector3d prev = at(path.front());
  for (size_t s = 0; s + 1 < path.size(); ++s) {
    for (int i = 1; i <= samples_per_segment; ++i) {
      const Eigen::Vector3d p = at(path[s] + (path[s + 1] - path[s]) * (static_cast<double>(i) / samples_per_segment));
      length += (p - prev).norm();
      prev = p;
    }
  }
  return length;
}

}  // namespace leaf_probe
