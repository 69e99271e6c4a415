// Generated dense chambers for the plant separation tests (issue 24 item 1): 3-6 potted plants whose strap leaves
// reach into their neighbours' and cross above and below them, sampled at 2 mm with 3 mm Gaussian noise, with pot
// walls, rims and soil; every point carries its truth (plant, and what it is). Nothing is read from disk; everything
// varies with the seed (layout, spacing 0.28-0.32 m, pot sizes and heights, stem thickness, leaf count and shape,
// how far and at what height the crossing leaves pass each other).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace leaf_probe {
namespace test {

struct CrossingScene {
  enum Kind { kLeaf, kStem, kPot, kSoil, kFloor };
  std::vector<Eigen::Vector3f> points;  ///< base_link, metres; the floor at z = -0.55 (below the crop box)
  std::vector<int> plant;               ///< truth plant per point (its pot's index), -1 for the floor
  std::vector<Kind> kind;
  std::vector<Eigen::Vector2d> pot_centres_m;
  std::vector<double> pot_radii_m;
  std::vector<double> rim_z_m;
  int crossings = 0;  ///< leaf pairs of neighbours made to cross
};

struct CrossingSceneOptions {
  int min_plants = 3;
  int max_plants = 6;
  double spacing_min_m = 0.28;
  double spacing_max_m = 0.32;
  double point_spacing_m = 0.002;
  double noise_m = 0.003;
  int stems_in_first_pot = 1;  ///< 2: the first pot holds two stems (one plant in the truth)
};

namespace crossing_detail {

constexpr double kFloorZ = -0.55;

struct Rng {
  explicit Rng(unsigned seed) : engine(seed) {}
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(engine); }
  int integer(int a, int b) { return std::uniform_int_distribution<int>(a, b)(engine); }
  double normal(double sigma) { return std::normal_distribution<double>(0.0, sigma)(engine); }
  std::mt19937 engine;
};

inline void add(CrossingScene& s, Rng& rng, double noise, const Eigen::Vector3d& p, int plant,
                CrossingScene::Kind kind) {
  s.points.emplace_back((p + Eigen::Vector3d(rng.normal(noise), rng.normal(noise), rng.normal(noise))).cast<float>());
  s.plant.push_back(plant);
  s.kind.push_back(kind);
}

struct Leaf {
  Eigen::Vector3d base;  ///< on the stem
  double azimuth = 0.0;  ///< top-view direction
  double length = 0.2;
  double width = 0.03;
  double rise = 0.5;       ///< initial elevation (rad)
  double curvature = 6.0;  ///< elevation lost per metre of leaf (droop)
};

/// The centreline point at arc length s (elevation falls linearly with s: an arching strap).
inline Eigen::Vector3d leafPoint(const Leaf& leaf, double s, Eigen::Vector3d* tangent = nullptr) {
  // Closed form of the integral of (cos e, sin e) with e = rise - curvature * s.
  const double k = std::max(leaf.curvature, 1e-6);
  const double e = leaf.rise - k * s;
  const double horizontal = (std::sin(leaf.rise) - std::sin(e)) / k;
  const double vertical = (std::cos(e) - std::cos(leaf.rise)) / k;
  const Eigen::Vector3d dir(std::cos(leaf.azimuth), std::sin(leaf.azimuth), 0.0);
  if (tangent) *tangent = (std::cos(e) * dir + Eigen::Vector3d(0, 0, std::sin(e))).normalized();
  return leaf.base + horizontal * dir + Eigen::Vector3d(0, 0, vertical);
}

inline void sampleLeaf(CrossingScene& s, Rng& rng, const CrossingSceneOptions& o, const Leaf& leaf, int plant) {
  const Eigen::Vector3d side(-std::sin(leaf.azimuth), std::cos(leaf.azimuth), 0.0);
  for (double t = 0.0; t <= leaf.length; t += o.point_spacing_m) {
    const double u = t / leaf.length;
    const double half = 0.5 * leaf.width * std::min(1.0, std::min(4.0 * u + 0.3, 3.0 * (1.0 - u) + 0.05));
    const Eigen::Vector3d c = leafPoint(leaf, t);
    for (double a = -half; a <= half; a += o.point_spacing_m) {
      add(s, rng, o.noise_m, c + a * side + Eigen::Vector3d(0, 0, -0.15 * std::abs(a)), plant, CrossingScene::kLeaf);
    }
  }
}

}  // namespace crossing_detail

inline CrossingScene crossingScene(unsigned seed, const CrossingSceneOptions& o = {}) {
  using namespace crossing_detail;
  Rng rng(seed * 7919u + 17u);
  CrossingScene s;
  const int n = rng.integer(o.min_plants, o.max_plants);
  // Layout: a row along y, or two rows (x) for 4 plants and more, every neighbour 0.28-0.32 m apart.
  const bool two_rows = n >= 4 && rng.uniform(0.0, 1.0) < 0.5;
  const int per_row = two_rows ? (n + 1) / 2 : n;
  std::vector<double> ys(per_row, 0.0);
  for (int i = 1; i < per_row; ++i) ys[i] = ys[i - 1] + rng.uniform(o.spacing_min_m, o.spacing_max_m);
  const double row_gap = rng.uniform(o.spacing_min_m, o.spacing_max_m);
  for (int i = 0; i < n; ++i) {
    const int row = two_rows ? i / per_row : 0;
    const int col = two_rows ? i % per_row : i;
    const double x = (two_rows ? 0.86 - 0.5 * row_gap + row * row_gap : 0.85) + rng.uniform(-0.01, 0.01);
    s.pot_centres_m.emplace_back(x, ys[col] - 0.5 * ys.back() + rng.uniform(-0.01, 0.01));
  }
  std::vector<double> stem_top(n);
  std::vector<std::vector<Eigen::Vector3d>> stems(n);
  for (int p = 0; p < n; ++p) {
    const Eigen::Vector2d c = s.pot_centres_m[p];
    // Pot: diameter 0.22-0.26 m (neighbours' rims 2 cm apart or more), 0.12-0.22 m tall, soil 1-3 cm below the rim.
    const double radius = rng.uniform(0.11, 0.13);
    const double height = rng.uniform(0.12, 0.22);
    const double rim = kFloorZ + height;
    const double soil = rim - rng.uniform(0.01, 0.03);
    s.pot_radii_m.push_back(radius);
    s.rim_z_m.push_back(rim);
    const double step_angle = o.point_spacing_m / radius;
    for (double a = 0.0; a < 2 * M_PI; a += step_angle) {
      const Eigen::Vector2d dir(std::cos(a), std::sin(a));
      for (double z = kFloorZ; z <= rim; z += o.point_spacing_m) {
        add(s, rng, o.noise_m, Eigen::Vector3d(c.x() + radius * dir.x(), c.y() + radius * dir.y(), z), p,
            CrossingScene::kPot);
      }
      for (double z = soil; z <= rim; z += o.point_spacing_m) {  // inside wall above the soil
        const double r = radius - 0.005;
        add(s, rng, o.noise_m, Eigen::Vector3d(c.x() + r * dir.x(), c.y() + r * dir.y(), z), p, CrossingScene::kPot);
      }
    }
    for (double x = -radius; x <= radius; x += o.point_spacing_m) {
      for (double y = -radius; y <= radius; y += o.point_spacing_m) {
        if (x * x + y * y > (radius - 0.006) * (radius - 0.006)) continue;
        add(s, rng, o.noise_m, Eigen::Vector3d(c.x() + x, c.y() + y, soil), p, CrossingScene::kSoil);
      }
    }
    // Stem(s): vertical cylinders 3-12 mm in radius, 0.15-0.30 m tall, leaning a little.
    const int stem_count = p == 0 ? o.stems_in_first_pot : 1;
    stem_top[p] = soil + rng.uniform(0.15, 0.30);
    for (int k = 0; k < stem_count; ++k) {
      const double offset = stem_count == 1 ? rng.uniform(0.0, 0.02) : 0.03;
      const double a = stem_count == 1 ? rng.uniform(0.0, 2 * M_PI) : M_PI * k + 0.5;
      const Eigen::Vector3d base(c.x() + offset * std::cos(a), c.y() + offset * std::sin(a), soil);
      const double r = rng.uniform(0.003, 0.012);
      const Eigen::Vector3d lean(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), 1.0);
      const double len = stem_top[p] - soil;
      for (double t = 0.0; t <= len; t += o.point_spacing_m) {
        const Eigen::Vector3d axis = base + t * lean;
        for (double a2 = 0.0; a2 < 2 * M_PI; a2 += o.point_spacing_m / r) {
          add(s, rng, o.noise_m, axis + r * Eigen::Vector3d(std::cos(a2), std::sin(a2), 0.0), p, CrossingScene::kStem);
        }
      }
      stems[p].push_back(base);  // pairs: base, top
      stems[p].push_back(base + len * lean);
    }
  }
  // Leaves: 4-10 per plant, spread around the stem at heights along it; some reach a neighbour.
  std::vector<std::vector<Leaf>> leaves(n);
  auto leafOn = [&](int p, double azimuth) {
    Leaf leaf;
    const size_t k = 2 * static_cast<size_t>(rng.integer(0, static_cast<int>(stems[p].size() / 2) - 1));
    const double f = rng.uniform(0.25, 0.95);
    leaf.base = stems[p][k] + f * (stems[p][k + 1] - stems[p][k]);
    leaf.azimuth = azimuth;
    leaf.length = rng.uniform(0.14, 0.26);
    leaf.width = rng.uniform(0.02, 0.035);
    leaf.rise = rng.uniform(0.2, 0.9);
    leaf.curvature = rng.uniform(3.0, 9.0);
    return leaf;
  };
  for (int p = 0; p < n; ++p) {
    const int count = rng.integer(4, 10);
    const double phase = rng.uniform(0.0, 2 * M_PI);
    for (int i = 0; i < count; ++i) {
      leaves[p].push_back(leafOn(p, phase + 2 * M_PI * i / count + rng.uniform(-0.3, 0.3)));
    }
  }
  // Crossings: for neighbours, one leaf of each toward the other, turned apart so that they cross in the top view;
  // the second's elevation is set so that it passes 4-40 mm above or below the first where they cross.
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      const Eigen::Vector2d d = s.pot_centres_m[b] - s.pot_centres_m[a];
      if (d.norm() > o.spacing_max_m + 0.03) continue;
      const double toward = std::atan2(d.y(), d.x());
      for (int pair = 0; pair < 2; ++pair) {  // one on each side of the line between the pots
        const double turn = rng.uniform(0.25, 0.6) * (pair == 0 ? -1.0 : 1.0);
        Leaf la = leafOn(a, toward + turn);
        Leaf lb = leafOn(b, toward + M_PI - turn);
        la.length = rng.uniform(0.24, 0.30);
        lb.length = rng.uniform(0.24, 0.30);
        // Where the two centrelines cross in the top view: search along la.
        double best = 1e9, sa = 0.0, sb = 0.0;
        for (double t = 0.02; t <= la.length; t += 0.002) {
          for (double u = 0.02; u <= lb.length; u += 0.002) {
            const double gap = (leafPoint(la, t) - leafPoint(lb, u)).head<2>().norm();
            if (gap < best) {
              best = gap;
              sa = t;
              sb = u;
            }
          }
        }
        if (best > 0.01) continue;  // they do not cross (too short, too steep)
        const double wanted = (rng.uniform(0.0, 1.0) < 0.5 ? -1.0 : 1.0) * rng.uniform(0.004, 0.04);
        const double z = lb.base.z() + leafPoint(la, sa).z() + wanted - leafPoint(lb, sb).z();
        // Keep the leaf on its stem: the base slides along the stem, else the pair is dropped.
        const Eigen::Vector3d& stem_base = stems[b][0];
        const Eigen::Vector3d& stem_end = stems[b][1];
        if (z < stem_base.z() + 0.03 || z > stem_end.z()) continue;
        lb.base = stem_base + (z - stem_base.z()) / (stem_end.z() - stem_base.z()) * (stem_end - stem_base);
        leaves[a].push_back(la);
        leaves[b].push_back(lb);
        ++s.crossings;
      }
    }
  }
  for (int p = 0; p < n; ++p) {
    for (const Leaf& leaf : leaves[p]) sampleLeaf(s, rng, o, leaf, p);
  }
  // Floor (below the crop box: outside the plant volume).
  for (double x = 0.45; x < 1.3; x += 0.01) {
    for (double y = -0.85; y < 0.85; y += 0.01)
      add(s, rng, o.noise_m, Eigen::Vector3d(x, y, kFloorZ), -1, CrossingScene::kFloor);
  }
  return s;
}

}  // namespace test
}  // namespace leaf_probe
