// Test support: depth images of known geometry, ray-cast analytically against axis-aligned boxes (no simulator,
// no pipeline code), with the camera optical frame (z forward, x right, y down) placed by T_base_camera.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "leaf_probe/perception/depth_image.h"

namespace leaf_probe::test {

struct Aabb {
  Eigen::Vector3d min_m, max_m;
  bool contains(const Eigen::Vector3d& p, double tolerance_m = 0.0) const {
    return (p.array() >= min_m.array() - tolerance_m).all() && (p.array() <= max_m.array() + tolerance_m).all();
  }
  /// Distance from p to the box surface (0 on it, positive inside or outside).
  double surfaceDistance(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d outside = (min_m - p).cwiseMax(p - max_m).cwiseMax(0.0);
    if (outside.squaredNorm() > 0.0) return outside.norm();
    return std::min((p - min_m).minCoeff(), (max_m - p).minCoeff());
  }
};

/// Entry distance along the ray (origin o, direction d) into the box; +inf if it misses.
inline double rayBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Aabb& box) {
  double t_near = 0.0, t_far = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < box.min_m[a] || o[a] > box.max_m[a]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double t0 = (box.min_m[a] - o[a]) / d[a], t1 = (box.max_m[a] - o[a]) / d[a];
    if (t0 > t1) std::swap(t0, t1);
    t_near = std::max(t_near, t0);
    t_far = std::min(t_far, t1);
    if (t_near > t_far) return std::numeric_limits<double>::infinity();
  }
  return t_near;
}

/// Kinect V2 depth intrinsics, optionally scaled down (fewer pixels, same field of view) for cheaper tests.
inline PinholeIntrinsics kinectIntrinsics(double scale = 1.0) {
  PinholeIntrinsics k{512, 424, 365.5, 367.3, 255.5, 211.5};
  k.width_px = static_cast<int>(std::lround(k.width_px * scale));
  k.height_px = static_cast<int>(std::lround(k.height_px * scale));
  k.fx *= scale;
  k.fy *= scale;
  k.cx = (k.width_px - 1) / 2.0;
  k.cy = (k.height_px - 1) / 2.0;
  return k;
}

/// Depth (mm, along the optical axis) of the nearest box per pixel; 0 where no box is hit.
inline DepthImage renderBoxes(const std::vector<Aabb>& boxes, const Isometry& T_base_camera,
                              const PinholeIntrinsics& k) {
  DepthImage image;
  image.intrinsics = k;
  image.depth_mm.assign(static_cast<size_t>(k.width_px) * k.height_px, 0);
  const Eigen::Vector3d o = T_base_camera.translation();
  for (int y = 0; y < k.height_px; ++y) {
    for (int x = 0; x < k.width_px; ++x) {
      const Eigen::Vector3d d_camera((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0);  // z = 1: t is the depth
      const Eigen::Vector3d d = T_base_camera.linear() * d_camera;
      double t = std::numeric_limits<double>::infinity();
      for (const Aabb& b : boxes) t = std::min(t, rayBox(o, d, b));
      if (std::isfinite(t)) image.depth_mm[y * k.width_px + x] = static_cast<uint16_t>(std::lround(t * 1000.0));
    }
  }
  return image;
}

/// Camera at `eye` looking at `target` (optical z forward), x axis horizontal.
inline Isometry lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d helper = std::abs(z.z()) < 0.95 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d x = helper.cross(z).normalized();
  Isometry T = Isometry::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

}  // namespace leaf_probe::test
