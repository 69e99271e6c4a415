// Synthetic potted plants unlike the shipped scenes, for the leaf segmenter's ground truth (header-only, fixed
// seeds): long narrow maize-like leaves whose bases touch a thick stem (1-2 cm), a pot at any height with a curved
// rim (a torus a few mm thick), an outer pot wall, bumpy soil, and optionally a stake and leaves touching each other.
// Two ways of seeing it:
//  - photogrammetry: every surface sampled from all sides at a given spacing with isotropic noise (phone scans:
//    2.3-2.5 mm spacing, ~1 mm noise);
//  - top view: a z-buffer from above at the scan spacing (profilometer-like), with depth noise.
// Every point keeps the label of the surface it came from; each leaf reports its distance and true normal.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "synthetic_plant.h"

namespace leaf_probe {
namespace test {

constexpr int kStakeLabel = -3;
constexpr int kSoilLabel = -4;

struct ScanSceneOptions {
  unsigned seed = 1;
  bool photogrammetry = true;  ///< false: top-view z-buffer
  double spacing_m = 0.0024;
  double noise_m = 0.001;
  int leaves = 6;
  double leaf_length_min_m = 0.20, leaf_length_max_m = 0.32;
  double leaf_width_min_m = 0.035, leaf_width_max_m = 0.05;
  double stem_radius_m = 0.008;               ///< 1.6 cm thick
  double stem_height_m = 0.22;                ///< above the soil
  Eigen::Vector3d pot_centre{0.0, 0.0, 0.0};  ///< centre of the rim circle
  double pot_radius_m = 0.09;
  double rim_tube_radius_m = 0.004;
  double pot_height_m = 0.16;
  double soil_depth_m = 0.025;
  bool stake = true;
  double stake_radius_m = 0.004;
  bool touching_leaves = true;  ///< pairs of leaves laid on top of each other near their tips
};

struct ScanScene {
  std::vector<SyntheticLeaf> leaves;
  pcl::PointCloud<pcl::PointXYZ> cloud;
  std::vector<int> labels;      ///< leaf index, kStemLabel, kPotLabel, kStakeLabel or kSoilLabel
  std::vector<double> area_m2;  ///< per leaf: true one-sided area (photogrammetry) or visible area (top view)
  ScanSceneOptions options;
};

namespace detail {

/// Samples a parametric surface at about one point per spacing^2 of area: `at(s, t)` with s, t in metres of arc.
template <typename At, typename Emit>
void sampleSheet(double s_length, double t_length, double spacing, std::mt19937& rng, At at, Emit emit) {
  std::uniform_real_distribution<double> jitter(0.0, 1.0);
  for (double s = 0.0; s < s_length; s += spacing) {
    for (double t = 0.0; t < t_length; t += spacing) {
      const double ss = std::min(s_length, s + jitter(rng) * spacing);
      const double tt = std::min(t_length, t + jitter(rng) * spacing);
      emit(at(ss, tt));
    }
  }
}

}  // namespace detail

inline ScanScene makeScanScene(const ScanSceneOptions& o) {
  ScanScene scene;
  scene.options = o;
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  auto range = [&](double lo, double hi) { return lo + (hi - lo) * uni(rng); };
  const Eigen::Vector3d soil_centre = o.pot_centre - Eigen::Vector3d(0, 0, o.soil_depth_m);
  const Eigen::Vector3d stem_base = soil_centre + Eigen::Vector3d(range(-0.01, 0.01), range(-0.01, 0.01), 0.0);
  const Eigen::Vector3d stem_top = stem_base + Eigen::Vector3d(0, 0, o.stem_height_m);

  // Leaves: bases on the stem surface (touching it), spiralling up, rising then drooping.
  const double yaw0 = range(0.0, 2.0 * M_PI);
  for (int i = 0; i < o.leaves; ++i) {
    const double f = o.leaves > 1 ? static_cast<double>(i) / (o.leaves - 1) : 0.5;
    const double yaw = yaw0 + i * (M_PI * 0.8) + range(-0.3, 0.3);  // near-distichous like maize
    const Eigen::Vector3d out(std::cos(yaw), std::sin(yaw), 0.0);
    const Eigen::Vector3d base =
        stem_base + Eigen::Vector3d(0, 0, (0.3 + 0.65 * f) * o.stem_height_m) + out * (o.stem_radius_m + 0.0005);
    SyntheticLeaf leaf;
    leaf.length_m = range(o.leaf_length_min_m, o.leaf_length_max_m);
    leaf.width_m = range(o.leaf_width_min_m, o.leaf_width_max_m);
    leaf.droop_per_m = range(1.5, 3.0);
    leaf.cup_per_m = range(0.0, 3.0);
    leaf.T_base_leaf = ::leaf_probe::test::detail::leafPose(base, yaw, range(0.35, 0.7), range(-0.2, 0.2));
    scene.leaves.push_back(leaf);
  }
  if (o.touching_leaves && scene.leaves.size() >= 2) {
    // The second leaf lies along the first one, 1.5 mm above it, overlapping a fifth of its width.
    SyntheticLeaf& b = scene.leaves[1];
    const SyntheticLeaf& a = scene.leaves[0];
    b = a;
    b.T_base_leaf.translation() +=
        Eigen::Vector3d(0, 0, 0.0015) + a.T_base_leaf.linear() * Eigen::Vector3d(0.04, 0.8 * a.width_m, 0);
    b.length_m = 0.8 * a.length_m;
  }

  std::normal_distribution<double> noise(0.0, o.noise_m);
  std::vector<Eigen::Vector3d> points;
  std::vector<int> labels;
  auto emitter = [&](int label) {
    return [&points, &labels, label](const Eigen::Vector3d& p) {
      points.push_back(p);
      labels.push_back(label);
    };
  };
  const double step = o.photogrammetry ? o.spacing_m : 0.5 * o.spacing_m;  // z-buffer: denser than the cells

  // Leaves: one sheet each (a thin leaf seen from both sides is one surface within the noise).
  for (size_t li = 0; li < scene.leaves.size(); ++li) {
    const SyntheticLeaf& leaf = scene.leaves[li];
    detail::sampleSheet(
        leaf.length_m, leaf.width_m, step, rng,
        [&](double u, double v) { return Eigen::Vector3d(u, v - 0.5 * leaf.width_m, 0.0); },
        [&](const Eigen::Vector3d& uv) {
          if (!leaf.inside(uv.x(), uv.y())) return;
          points.push_back(leaf.surfacePoint(uv.x(), uv.y()));
          labels.push_back(static_cast<int>(li));
        });
  }
  auto cylinder = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius, int label) {
    const Eigen::Vector3d axis = (b - a).normalized();
    const Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
    detail::sampleSheet((b - a).norm(), 2.0 * M_PI * radius, step, rng,
                        [&](double s, double t) {
                          const double th = t / radius;
                          return Eigen::Vector3d(a + axis * s + radius * (std::cos(th) * e1 + std::sin(th) * e2));
                        },
                        emitter(label));
    // Top cap.
    detail::sampleSheet(
        radius, 2.0 * M_PI * radius, step, rng,
        [&](double s, double t) {
          const double th = t / radius;
          return Eigen::Vector3d(b + s * (std::cos(th) * e1 + std::sin(th) * e2));
        },
        [&](const Eigen::Vector3d& p) {
          if (uni(rng) < 0.5) emitter(label)(p);  // fewer samples near the centre
        });
  };
  cylinder(stem_base, stem_top, o.stem_radius_m, kStemLabel);
  if (o.stake) {
    const Eigen::Vector3d at = stem_base + Eigen::Vector3d(0.03, -0.02, 0.0);
    cylinder(at, at + Eigen::Vector3d(0, 0, o.stem_height_m + 0.08), o.stake_radius_m, kStakeLabel);
  }
  // Pot rim: a torus around the rim circle; outer wall down from it, slightly tapered.
  const double R = o.pot_radius_m, r = o.rim_tube_radius_m;
  detail::sampleSheet(
      2.0 * M_PI * R, 2.0 * M_PI * r, step, rng,
      [&](double s, double t) {
        const double phi = s / R, th = t / r;
        const Eigen::Vector3d radial(std::cos(phi), std::sin(phi), 0.0);
        return Eigen::Vector3d(o.pot_centre + (R + r * std::cos(th)) * radial +
                               Eigen::Vector3d(0, 0, r * std::sin(th)));
      },
      emitter(kPotLabel));
  detail::sampleSheet(
      2.0 * M_PI * R, o.pot_height_m, step, rng,
      [&](double s, double t) {
        const double phi = s / R;
        const double radius = R + r - 0.12 * t;
        return Eigen::Vector3d(o.pot_centre + radius * Eigen::Vector3d(std::cos(phi), std::sin(phi), 0.0) -
                               Eigen::Vector3d(0, 0, t));
      },
      emitter(kPotLabel));
  // Soil: a bumpy disc inside the rim.
  detail::sampleSheet(
      2.0 * R, 2.0 * R, step, rng,
      [&](double s, double t) {
        const double x = s - R, y = t - R;
        const double bump = 0.003 * std::sin(x * 260.0) * std::cos(y * 210.0) + 0.0015 * std::sin((x + y) * 700.0);
        return Eigen::Vector3d(soil_centre + Eigen::Vector3d(x, y, bump));
      },
      [&](const Eigen::Vector3d& p) {
        if (std::hypot(p.x() - soil_centre.x(), p.y() - soil_centre.y()) < R - r) {
          points.push_back(p);
          labels.push_back(kSoilLabel);
        }
      });

  scene.area_m2.assign(scene.leaves.size(), 0.0);
  if (o.photogrammetry) {
    for (size_t k = 0; k < points.size(); ++k) {
      const Eigen::Vector3d p = points[k] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      scene.cloud.push_back(
          pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
      scene.labels.push_back(labels[k]);
      if (labels[k] >= 0) scene.area_m2[labels[k]] += o.spacing_m * o.spacing_m;
    }
  } else {
    const double half = R + r + 0.4;
    const double cell = o.spacing_m;
    const int n = static_cast<int>(std::ceil(2.0 * half / cell));
    ::leaf_probe::test::detail::ZBuffer zb(o.pot_centre.x() - half, o.pot_centre.y() - half, cell, n, n);
    for (size_t k = 0; k < points.size(); ++k) zb.splat(points[k], labels[k]);
    for (size_t k = 0; k < zb.z.size(); ++k) {
      if (!std::isfinite(zb.z[k])) continue;
      Eigen::Vector3f p = zb.point[k];
      p.z() += static_cast<float>(noise(rng));
      scene.cloud.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      scene.labels.push_back(zb.label[k]);
      if (zb.label[k] >= 0) {
        Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
        scene.leaves[zb.label[k]].distance(zb.point[k].cast<double>(), &normal, 0.01);
        scene.area_m2[zb.label[k]] += cell * cell / std::max(0.05, std::abs(normal.z()));
      }
    }
  }
  scene.cloud.width = static_cast<uint32_t>(scene.cloud.size());
  scene.cloud.height = 1;
  return scene;
}

}  // namespace test
}  // namespace leaf_probe
