// Realistic coarse scans of potted plants for the leaf segmenter's ground truth (header-only, fixed seeds), unlike
// the shipped scenes and unlike test/support/synthetic_scan.h:
//  - strap-leaved (maize-like) plants: long, narrow blades that rise, bend and droop, twist about the midrib, are
//    gutter-shaped with wavy margins, and leave the stem from a sheath wrapped around it (the blade base touches the
//    stem); or broad-leaved plants: ovate, cupped or domed blades on petioles;
//  - thick stems (1.4..2.8 cm), stakes, pots of other sizes and heights with torus rims or flat lips, bumpy soil;
//  - sensors: phone photogrammetry (cameras all around, isotropic noise, floaters) or a Kinect-class depth camera
//    (a few views from one side, only surfaces facing it, noise along the ray); density follows how squarely a
//    surface faces the nearest camera, and holes are cut where reconstruction fails.
// Every surface is sampled finely without noise as ground truth (label and true normal per sample); every cloud
// point keeps the label of the surface it came from.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace leaf_probe {
namespace test {

// Labels: >= 0 a leaf blade, negative the other organs and parts.
constexpr int kCoarseStem = -1;
constexpr int kCoarsePot = -2;
constexpr int kCoarseStake = -3;
constexpr int kCoarseSoil = -4;
constexpr int kCoarseSheath = -5;   ///< the part of a maize leaf wrapped around the stem: a tube, not probeable
constexpr int kCoarsePetiole = -6;  ///< broad leaves' stalks

inline const char* coarseLabelName(int label) {
  switch (label) {
    case kCoarseStem:
      return "stem";
    case kCoarsePot:
      return "pot";
    case kCoarseStake:
      return "stake";
    case kCoarseSoil:
      return "soil";
    case kCoarseSheath:
      return "sheath";
    case kCoarsePetiole:
      return "petiole";
    default:
      return "leaf";
  }
}

enum class CoarseSensor { kPhotogrammetry, kDepthCamera };

struct CoarsePlantOptions {
  unsigned seed = 1;
  bool strap_leaves = true;  ///< false: broad leaves on petioles
  CoarseSensor sensor = CoarseSensor::kPhotogrammetry;
  double spacing_m = 0.0024;  ///< on surfaces facing a camera squarely
  double noise_m = 0.001;     ///< sigma (photogrammetry: isotropic; depth camera: along the ray)
  double hole_area_fraction = 0.06;
  double floater_fraction = 0.005;  ///< photogrammetry: points a few noise sigmas off their surface
  double truth_step_m = 0.001;
};

struct CoarsePlant {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  std::vector<int> labels;  ///< per cloud point: the surface it was sampled from
  // Ground truth: noise-free samples of every surface, with label and unit normal.
  std::vector<Eigen::Vector3f> truth_points;
  std::vector<Eigen::Vector3f> truth_normals;
  std::vector<int> truth_labels;
  std::vector<double> observed_area_m2;  ///< per leaf: area the sensor saw (outside holes, facing a camera)
  int leaves = 0;
  std::string description;
};

namespace coarse_detail {

struct Sample {
  Eigen::Vector3d p, n;
  double area;
  int label;
};

// Samples f(s, t) on [0, s_len] x [0, t_len] on a jittered grid of `step`; normal and area element from the
// parametric derivatives (so any parametrisation works). `closed`: outward normals are meaningful (tubes).
template <typename F>
void sampleSurface(double s_len, double t_len, double step, std::mt19937& rng, int label, F f,
                   std::vector<Sample>& out) {
  std::uniform_real_distribution<double> jitter(0.0, 1.0);
  const double h = 1e-5;
  for (double s = 0.0; s < s_len; s += step) {
    for (double t = 0.0; t < t_len; t += step) {
      const double ss = std::min(s_len - 1e-9, s + jitter(rng) * step);
      const double tt = std::min(t_len - 1e-9, t + jitter(rng) * step);
      bool inside = true;
      const Eigen::Vector3d p = f(ss, tt, inside);
      if (!inside) continue;
      bool unused = true;
      const Eigen::Vector3d ds = (f(ss + h, tt, unused) - p) / h;
      const Eigen::Vector3d dt = (f(ss, tt + h, unused) - p) / h;
      const Eigen::Vector3d c = ds.cross(dt);
      const double norm = c.norm();
      if (!(norm > 1e-12)) continue;
      // The jittered cell may be clipped at the domain's end: its area is the clipped cell's.
      const double cell = std::min(step, s_len - s) * std::min(step, t_len - t);
      out.push_back({p, c / norm, norm * cell, label});
    }
  }
}

// Tube around a straight or gently bent axis: a(s) the axis, radius(s).
template <typename Axis, typename Radius>
void sampleTube(double length, double max_radius, double step, std::mt19937& rng, int label, Axis axis, Radius radius,
                std::vector<Sample>& out, double angle0 = 0.0, double angle_span = 2.0 * M_PI) {
  sampleSurface(
      length, angle_span * max_radius, step, rng, label,
      [&](double s, double t, bool&) {
        const Eigen::Vector3d a = axis(s);
        const Eigen::Vector3d tangent = (axis(s + 1e-4) - a).normalized();
        const Eigen::Vector3d e1 = tangent.unitOrthogonal(), e2 = tangent.cross(e1);
        const double th = angle0 + t / max_radius;
        return Eigen::Vector3d(a + radius(s) * (std::cos(th) * e1 + std::sin(th) * e2));
      },
      out);
}

}  // namespace coarse_detail

inline CoarsePlant makeCoarsePlant(const CoarsePlantOptions& o) {
  using coarse_detail::Sample;
  std::mt19937 rng(o.seed * 7919u + (o.strap_leaves ? 11u : 23u));
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  auto range = [&](double lo, double hi) { return lo + (hi - lo) * uni(rng); };
  std::vector<Sample> samples;
  const double step = o.truth_step_m;

  // Pot and soil (the rim's top at z = 0).
  const double pot_radius = range(0.06, 0.13);
  const double pot_height = range(0.08, 0.22);
  const double soil_depth = range(0.01, 0.045);
  const bool flat_lip = uni(rng) < 0.5;
  const double rim_tube = range(0.003, 0.006);
  const double lip_width = range(0.005, 0.009);
  const Eigen::Vector3d soil_centre(0.0, 0.0, -soil_depth);
  CoarsePlant plant;
  // Rim: a torus, or a flat horizontal lip (as wide as a probe patch is not: 5..9 mm) over a thin wall.
  if (flat_lip) {
    coarse_detail::sampleSurface(
        2.0 * M_PI * pot_radius, lip_width, step, rng, kCoarsePot,
        [&](double s, double t, bool&) {
          const double phi = s / pot_radius;
          return Eigen::Vector3d((pot_radius + t) * std::cos(phi), (pot_radius + t) * std::sin(phi), 0.0);
        },
        samples);
  } else {
    coarse_detail::sampleSurface(
        2.0 * M_PI * pot_radius, 2.0 * M_PI * rim_tube, step, rng, kCoarsePot,
        [&](double s, double t, bool&) {
          const double phi = s / pot_radius, th = t / rim_tube;
          const double r = pot_radius + rim_tube + rim_tube * std::cos(th);
          return Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), rim_tube * std::sin(th) - rim_tube);
        },
        samples);
  }
  const double outer = pot_radius + (flat_lip ? lip_width : 2.0 * rim_tube);
  const double taper = range(0.08, 0.2);
  coarse_detail::sampleSurface(
      2.0 * M_PI * outer, pot_height, step, rng, kCoarsePot,
      [&](double s, double t, bool&) {
        const double phi = s / outer, r = outer - taper * t;
        return Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), -t - 0.002);
      },
      samples);
  // Inner wall between rim and soil.
  coarse_detail::sampleSurface(
      2.0 * M_PI * pot_radius, soil_depth, step, rng, kCoarsePot,
      [&](double s, double t, bool&) {
        const double phi = s / pot_radius;
        return Eigen::Vector3d(pot_radius * std::cos(phi), pot_radius * std::sin(phi), -t);
      },
      samples);
  const double bump_amp = range(0.0015, 0.004), bump_f1 = range(120.0, 300.0), bump_f2 = range(120.0, 300.0);
  coarse_detail::sampleSurface(
      2.0 * pot_radius, 2.0 * pot_radius, step, rng, kCoarseSoil,
      [&](double s, double t, bool& inside) {
        const double x = s - pot_radius, y = t - pot_radius;
        inside = std::hypot(x, y) < pot_radius - 0.001;
        const double bump = bump_amp * std::sin(x * bump_f1) * std::cos(y * bump_f2) +
                            0.4 * bump_amp * std::sin((x - 0.7 * y) * 2.3 * bump_f1);
        return Eigen::Vector3d(soil_centre + Eigen::Vector3d(x, y, bump));
      },
      samples);

  // Stem: thick, leaning, tapering; a rounded top.
  const double stem_radius = range(0.007, 0.014);
  const double stem_height = o.strap_leaves ? range(0.16, 0.45) : range(0.12, 0.3);
  const Eigen::Vector3d stem_base = soil_centre + Eigen::Vector3d(range(-0.015, 0.015), range(-0.015, 0.015), -0.005);
  const Eigen::Vector3d lean(range(-0.08, 0.08), range(-0.08, 0.08), 1.0);
  const Eigen::Vector3d stem_dir = lean.normalized();
  auto stem_axis = [&](double s) { return Eigen::Vector3d(stem_base + stem_dir * s); };
  auto stem_radius_at = [&](double s) { return stem_radius * (1.0 - 0.35 * s / stem_height); };
  coarse_detail::sampleTube(stem_height, stem_radius, step, rng, kCoarseStem, stem_axis, stem_radius_at, samples);
  const double top_radius = stem_radius_at(stem_height);
  coarse_detail::sampleSurface(
      0.5 * M_PI * top_radius, 2.0 * M_PI * top_radius, step, rng, kCoarseStem,
      [&](double s, double t, bool&) {
        const double el = s / top_radius, az = t / top_radius;
        const Eigen::Vector3d e1 = stem_dir.unitOrthogonal(), e2 = stem_dir.cross(e1);
        return Eigen::Vector3d(stem_axis(stem_height) +
                               top_radius *
                                   (std::sin(el) * stem_dir + std::cos(el) * (std::cos(az) * e1 + std::sin(az) * e2)));
      },
      samples);
  // Stake: a thin rod beside the stem, sometimes none.
  const bool stake = uni(rng) < 0.75;
  if (stake) {
    const double az = range(0.0, 2.0 * M_PI), dist = stem_radius + range(0.012, 0.04);
    const Eigen::Vector3d at = stem_base + dist * Eigen::Vector3d(std::cos(az), std::sin(az), 0.0);
    const Eigen::Vector3d dir = Eigen::Vector3d(range(-0.05, 0.05), range(-0.05, 0.05), 1.0).normalized();
    const double r = range(0.0025, 0.006), len = stem_height + range(0.03, 0.15);
    coarse_detail::sampleTube(
        len, r, step, rng, kCoarseStake, [&](double s) { return Eigen::Vector3d(at + dir * s); },
        [&](double) { return r; }, samples);
  }

  // Leaves.
  const int leaves = o.strap_leaves ? static_cast<int>(range(4.0, 10.99)) : static_cast<int>(range(3.0, 8.99));
  plant.leaves = leaves;
  const double azimuth0 = range(0.0, 2.0 * M_PI);
  for (int i = 0; i < leaves; ++i) {
    const double f = leaves > 1 ? static_cast<double>(i) / (leaves - 1) : 0.5;
    if (o.strap_leaves) {
      // Maize: near-distichous (alternating sides), lower leaves longer; the blade starts at the stem surface
      // above a sheath wrapped around the stem.
      const double azimuth = azimuth0 + i * M_PI + range(-0.5, 0.5);
      const double length = range(0.15, 0.55) * (1.15 - 0.4 * f);
      const double width = range(0.025, 0.08);
      const double elevation0 = range(0.5, 1.25);                          // 30..70 deg at the base
      const double bend = range(2.0, 9.0) / std::max(0.2, length) * 0.25;  // 0.5..2.3 rad over the leaf
      const double twist = range(-1.6, 1.6);                               // rad from base to tip
      const double gutter = range(2.0, 12.0);                              // cross-section curvature, 1/m
      const double wave_amp = range(0.0, 0.003), wave_len = range(0.03, 0.07);
      const double node = (0.18 + 0.8 * f) * stem_height;
      const double sheath_len = range(0.03, 0.07);
      const Eigen::Vector3d heading(std::cos(azimuth), std::sin(azimuth), 0.0);
      const double r_node = stem_radius_at(node);
      // Sheath: a sleeve 0.8 mm outside the stem over ~300 deg, up to the node.
      const double s0 = std::max(0.0, node - sheath_len);
      coarse_detail::sampleTube(
          node - s0, r_node + 0.0008, step, rng, kCoarseSheath, [&](double s) { return stem_axis(s0 + s); },
          [&](double s) { return stem_radius_at(s0 + s) + 0.0008; }, samples, range(0.0, 2.0 * M_PI),
          range(1.5, 1.9) * M_PI);
      const Eigen::Vector3d origin = stem_axis(node) + heading * (r_node + 0.0008);
      const Eigen::Vector3d side0 = Eigen::Vector3d::UnitZ().cross(heading);
      const int label = i;
      // Across the blade t runs over the widest width in metres (the sampling step is a length on the surface);
      // tt, from 0 to 2, is where across the local width a point lies.
      coarse_detail::sampleSurface(
          length, width, step, rng, label,
          [&](double s, double t, bool&) {
            const double tt = 2.0 * t / width;
            // Midrib in closed form: elevation falls linearly with arc length (rising, then drooping).
            const double e = elevation0 - bend * s;
            const Eigen::Vector3d mid = origin + heading * ((std::sin(elevation0) - std::sin(e)) / bend) +
                                        Eigen::Vector3d::UnitZ() * ((std::cos(e) - std::cos(elevation0)) / bend);
            const Eigen::Vector3d tangent = std::cos(e) * heading + std::sin(e) * Eigen::Vector3d::UnitZ();
            const Eigen::Vector3d side = Eigen::AngleAxisd(twist * s / length, tangent) * side0;
            const Eigen::Vector3d up = tangent.cross(side).normalized();
            const double u = s / length;
            const double w = width * (u < 0.4 ? 0.45 + 0.55 * std::sin(0.5 * M_PI * u / 0.4)
                                              : std::pow(std::max(0.0, 1.0 - (u - 0.4) / 0.6), 0.7) + 0.02);
            const double v = (tt - 1.0) * 0.5 * w;  // across, metres
            const double lift =
                gutter * v * v + wave_amp * std::sin(2.0 * M_PI * s / wave_len) * std::pow(std::abs(tt - 1.0), 3.0);
            return Eigen::Vector3d(mid + side * v + up * lift);
          },
          samples);
    } else {
      // Broad leaves on petioles, spiralling (golden angle), nearly horizontal to drooping, cupped or domed.
      const double azimuth = azimuth0 + i * 2.39996 + range(-0.2, 0.2);
      const double length = range(0.06, 0.2);
      const double width = length * range(0.55, 0.9);
      const double petiole_len = range(0.03, 0.09), petiole_r = range(0.0015, 0.0028);
      const double petiole_el = range(0.3, 0.9);
      const double node = (0.3 + 0.68 * f) * stem_height;
      const Eigen::Vector3d heading(std::cos(azimuth), std::sin(azimuth), 0.0);
      const Eigen::Vector3d p0 = stem_axis(node) + heading * stem_radius_at(node) * 0.8;
      auto petiole = [&](double s) {
        const double e = petiole_el - 4.0 * s;
        return Eigen::Vector3d(p0 + heading * (std::sin(petiole_el) - std::sin(e)) / 4.0 +
                               Eigen::Vector3d::UnitZ() * (std::cos(e) - std::cos(petiole_el)) / 4.0);
      };
      coarse_detail::sampleTube(
          petiole_len, petiole_r, step, rng, kCoarsePetiole, petiole, [&](double) { return petiole_r; }, samples);
      const Eigen::Vector3d origin = petiole(petiole_len);
      const double elevation0 = range(-0.2, 0.45);
      const double bend = range(0.5, 6.0);
      const double cup = range(-15.0, 15.0);  // 1/m: cupped (+) or domed (-)
      const double wave_amp = range(0.0, 0.002);
      const double skew = std::log(0.5) / std::log(range(0.35, 0.55));
      const Eigen::Vector3d side0 = Eigen::Vector3d::UnitZ().cross(heading);
      const int label = i;
      coarse_detail::sampleSurface(
          length, width, step, rng, label,
          [&](double s, double t, bool& inside) {
            const double tt = 2.0 * t / width;  // as for strap leaves
            const double e = elevation0 - bend * s;
            const double b = std::abs(bend) > 1e-6 ? bend : 1e-6;
            const Eigen::Vector3d mid = origin + heading * ((std::sin(elevation0) - std::sin(e)) / b) +
                                        Eigen::Vector3d::UnitZ() * ((std::cos(e) - std::cos(elevation0)) / b);
            const Eigen::Vector3d tangent = std::cos(e) * heading + std::sin(e) * Eigen::Vector3d::UnitZ();
            const Eigen::Vector3d up = tangent.cross(side0).normalized();
            const double u = s / length;
            const double half = 0.5 * width * std::pow(std::sin(M_PI * std::pow(u, skew)), 0.6);
            const double v = (tt - 1.0) * 0.5 * width;
            inside = std::abs(v) <= half;
            const double lift = cup * v * v + wave_amp * std::sin(40.0 * M_PI * u) * std::abs(v) / (0.5 * width);
            return Eigen::Vector3d(mid + side0 * v + up * lift);
          },
          samples);
    }
  }

  // Sensor: cameras (unit directions from the plant to the camera) and where reconstruction fails (holes).
  std::vector<Eigen::Vector3d> cameras;
  const bool depth = o.sensor == CoarseSensor::kDepthCamera;
  if (depth) {
    const double az0 = range(0.0, 2.0 * M_PI);
    for (int k = 0; k < 3; ++k) {
      const double az = az0 + (k - 1) * 0.7, el = range(0.6, 1.0);
      cameras.push_back(Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)));
    }
  } else {
    for (int k = 0; k < 12; ++k) {
      const double az = k * M_PI / 6.0, el = k % 2 ? 0.35 : 0.8;
      cameras.push_back(Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)));
    }
    cameras.push_back(Eigen::Vector3d(0.2, 0.0, 1.0).normalized());
  }
  double total_area = 0.0;
  for (const auto& s : samples) total_area += s.area;
  std::vector<std::pair<Eigen::Vector3d, double>> holes;
  double hole_area = 0.0;
  std::uniform_int_distribution<size_t> pick(0, samples.size() - 1);
  while (hole_area < o.hole_area_fraction * total_area) {
    const double r = range(0.003, 0.012);
    holes.push_back({samples[pick(rng)].p, r});
    hole_area += M_PI * r * r;
  }
  auto in_hole = [&](const Eigen::Vector3d& p) {
    for (const auto& [c, r] : holes) {
      if ((p - c).squaredNorm() < r * r) return true;
    }
    return false;
  };

  std::normal_distribution<double> gauss(0.0, 1.0);
  plant.observed_area_m2.assign(static_cast<size_t>(leaves), 0.0);
  const double point_area = o.spacing_m * o.spacing_m;
  for (const auto& s : samples) {
    plant.truth_points.push_back(s.p.cast<float>());
    plant.truth_normals.push_back(s.n.cast<float>());
    plant.truth_labels.push_back(s.label);
    // Leaves are seen from both sides; closed surfaces (stem, pot, stake, sheath, petiole) only from outside.
    const bool two_sided = s.label >= 0 || s.label == kCoarseSoil;
    double facing = 0.0;
    Eigen::Vector3d ray = cameras.front();
    for (const auto& c : cameras) {
      const double d = two_sided ? std::abs(s.n.dot(c)) : s.n.dot(c);
      if (d > facing) {
        facing = d;
        ray = c;
      }
    }
    if (facing < (depth ? 0.15 : 0.05) || in_hole(s.p)) continue;
    if (s.label >= 0) plant.observed_area_m2[static_cast<size_t>(s.label)] += s.area;
    // Denser where a camera faces the surface squarely (matching and depth pixels both thin out at grazing angles).
    const double keep = s.area / point_area * (0.3 + 0.8 * facing);
    if (uni(rng) >= keep) continue;
    Eigen::Vector3d p = s.p;
    if (depth) {
      p += ray * (o.noise_m * gauss(rng)) + 0.3 * o.noise_m * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
    } else {
      p += o.noise_m * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
      if (uni(rng) < o.floater_fraction) p += s.n * (o.noise_m * range(3.0, 6.0) * (uni(rng) < 0.5 ? -1.0 : 1.0));
    }
    plant.cloud.push_back(
        pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
    plant.labels.push_back(s.label);
  }
  plant.cloud.width = static_cast<uint32_t>(plant.cloud.size());
  plant.cloud.height = 1;
  plant.description = std::string(o.strap_leaves ? "strap" : "broad") + " seed " + std::to_string(o.seed) + ", " +
                      std::to_string(leaves) + " leaves, stem " + std::to_string(stem_radius * 2e3).substr(0, 4) +
                      " mm, pot r " + std::to_string(pot_radius * 1e3).substr(0, 4) + " mm " +
                      (flat_lip ? "flat lip" : "torus rim") + (stake ? ", stake" : "");
  return plant;
}

}  // namespace test
}  // namespace leaf_probe
