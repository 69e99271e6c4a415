// Scans of grown simulated plants for the leaf tracking tests (header-only, fixed seeds): one pot with a plant
// (sim scene), its leaves and stem and what a scan from above sees of the pot (rim, upper walls, soil), sampled at
// about one point per (1 mm)^2 with 0.3 mm Gaussian noise; every point keeps its true leaf index.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include "leaf_probe/sim/scene.h"

namespace leaf_probe {
namespace test {

inline constexpr double kSpacingM = 0.001;
inline constexpr double kNoiseM = 0.0003;
inline constexpr int kStemLabel = -1;
inline constexpr int kPotLabel = -2;

/// One day's scan of a plant: points sampled from the true surfaces, each with its true leaf (or kStem/kPot).
struct DayScan {
  std::vector<Eigen::Vector3f> points;
  std::vector<int> labels;
  std::map<int, double> leaf_area_m2;
  Eigen::Vector3d pot_centre = Eigen::Vector3d::Zero();
};

inline SceneConfig onePotScene(const PlantSpec& plant) {
  SceneConfig scene;
  scene.name = "tracking";
  PotConfig pot;
  pot.x_m = 0.85;
  pot.y_m = 0.0;
  pot.plant = plant;
  scene.pots.push_back(pot);
  return scene;
}

/// The plant (leaves, stem) and, `with_pot`, what a scan from above sees of the pot (rim, inner wall, soil; the
/// outer wall's facets reach the floor and are left out), sampled at about one point per spacing^2 with Gaussian
/// noise; `cut_leaf` is cut off (no points).
inline DayScan scanDay(const SceneConfig& config, unsigned seed, int cut_leaf = -1, bool with_pot = true) {
  DayScan scan;
  auto scene = buildScene(config);
  if (!scene.ok()) return scan;  // empty: the caller's checks fail
  const PotConfig& pot = config.pots[0];
  const double rim_z = config.chamber.interior_min_m.z() + pot.height_m;
  scan.pot_centre = Eigen::Vector3d(pot.x_m, pot.y_m, rim_z);
  constexpr double kVisibleWallM = 0.025;  // of the pot's walls below the rim: the inner wall and the soil
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, kNoiseM);
  const TriangleMesh& mesh = scene->mesh;
  for (size_t t = 0; t < mesh.size(); ++t) {
    const SurfaceLabel& label = scene->labels[mesh.triangle_labels[t]];
    int truth;
    if (label.kind == SurfaceKind::kLeaf) {
      truth = label.leaf;
    } else if (label.kind == SurfaceKind::kStem) {
      truth = kStemLabel;
    } else if (label.kind == SurfaceKind::kPot || label.kind == SurfaceKind::kSoil) {
      truth = kPotLabel;
    } else {
      continue;
    }
    if (truth == cut_leaf) continue;
    const Eigen::Vector3d a = mesh.vertices[mesh.triangles[t][0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[mesh.triangles[t][1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[mesh.triangles[t][2]].cast<double>();
    if (truth == kPotLabel && (!with_pot || std::min({a.z(), b.z(), c.z()}) < rim_z - kVisibleWallM)) continue;
    const double area = 0.5 * (b - a).cross(c - a).norm();
    if (truth >= 0) scan.leaf_area_m2[truth] += area;
    const double expected = area / (kSpacingM * kSpacingM);
    const int count = static_cast<int>(expected) + (unit(rng) < expected - std::floor(expected) ? 1 : 0);
    for (int k = 0; k < count; ++k) {
      double u = unit(rng), v = unit(rng);
      if (u + v > 1.0) {
        u = 1.0 - u;
        v = 1.0 - v;
      }
      const Eigen::Vector3d p = a + u * (b - a) + v * (c - a);
      scan.points.push_back((p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))).cast<float>());
      scan.labels.push_back(truth);
    }
  }
  return scan;
}

}  // namespace test
}  // namespace leaf_probe
