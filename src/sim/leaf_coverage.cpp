#include "leaf_probe/sim/leaf_coverage.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "leaf_probe/geometry/point_grid.h"
#include "leaf_probe/sim/probe_scoring.h"

namespace leaf_probe {

namespace {

/// Area of triangle i of `mesh` seen by `scan`: a barycentric lattice of about `spacing_m`, each sample weighing
/// its share of the area, seen when a scan point lies within `within_m`.
double seenArea(const TriangleMesh& mesh, size_t i, const PointGrid& scan, double spacing_m, double within_m) {
  const Eigen::Vector3i t = mesh.triangles[i];
  const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>();
  const Eigen::Vector3d b = mesh.vertices[t[1]].cast<double>();
  const Eigen::Vector3d c = mesh.vertices[t[2]].cast<double>();
  const double area = 0.5 * (b - a).cross(c - a).norm();
  if (!(area > 0.0)) return 0.0;
  const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
  const int k = std::max(1, static_cast<int>(std::ceil(longest / spacing_m)));
  // k^2 samples: the centroids of the k^2 sub-triangles of a k-fold subdivision (equal areas).
  size_t seen = 0;
  for (int i1 = 0; i1 < k; ++i1) {
    for (int i2 = 0; i1 + i2 < k; ++i2) {
      // The upright sub-triangle at (i1, i2) and, where it exists, the inverted one beside it.
      const double u = (i1 + 1.0 / 3.0) / k, v = (i2 + 1.0 / 3.0) / k;
      if (scan.anyWithin(a + u * (b - a) + v * (c - a), within_m)) ++seen;
      if (i1 + i2 + 1 < k) {
        const double u2 = (i1 + 2.0 / 3.0) / k, v2 = (i2 + 2.0 / 3.0) / k;
        if (scan.anyWithin(a + u2 * (b - a) + v2 * (c - a), within_m)) ++seen;
      }
    }
  }
  return area * static_cast<double>(seen) / (static_cast<double>(k) * k);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  return v[m];
}

}  // namespace

LeafCoverageScore scoreLeafCoverage(const Scene& scene, const GroundTruth& truth, const JobCoverageInput& job,
                                    const LeafCoverageRules& rules) {
  LeafCoverageScore score;
  score.scored = true;
  score.min_leaf_area_m2 = rules.min_leaf_area_m2;
  score.seen_within_m = rules.seen_within_m;
  score.steep_slant_deg = rules.steep_slant_deg;
  const PointGrid scan(job.scan_points, std::max(rules.seen_within_m, 1e-3));
  for (size_t i = 0; i < scene.mesh.size(); ++i) {
    const LabelId label = scene.mesh.triangle_labels[i];
    if (label >= scene.labels.size() || scene.labels[label].kind != SurfaceKind::kLeaf) continue;
    const Eigen::Vector3i t = scene.mesh.triangles[i];
    const Eigen::Vector3d a = scene.mesh.vertices[t[0]].cast<double>();
    score.leaf_area_m2 +=
        0.5 * (scene.mesh.vertices[t[1]].cast<double>() - a).cross(scene.mesh.vertices[t[2]].cast<double>() - a).norm();
    score.leaf_area_seen_m2 += seenArea(scene.mesh, i, scan, rules.sample_spacing_m, rules.seen_within_m);
  }
  const std::vector<double> areas = truth.labelAreas();
  auto large = [&](LabelId label) {
    return label < scene.labels.size() && scene.labels[label].kind == SurfaceKind::kLeaf && label < areas.size() &&
           areas[label] > rules.min_leaf_area_m2;
  };
  for (LabelId label = 0; label < scene.labels.size(); ++label) score.leaves += large(label) ? 1 : 0;
  std::set<LabelId> with_candidate, probed;
  for (const Eigen::Vector3d& p : job.candidate_positions) {
    const SurfaceQuery q = truth.closest(p, rules.on_leaf_m);
    if (q.found && large(q.label)) with_candidate.insert(q.label);
  }
  std::vector<double> steep_errors;
  for (const ScoredProbe& probe : job.probes) {
    if (large(probe.leaf)) probed.insert(probe.leaf);
    if (probe.slant_deg > rules.steep_slant_deg) steep_errors.push_back(probe.angle_error_deg);
  }
  score.leaves_with_candidate = with_candidate.size();
  score.leaves_probed = probed.size();
  score.steep_probes = steep_errors.size();
  score.steep_angle_error_median_deg = median(steep_errors);
  score.steep_angle_error_max_deg =
      steep_errors.empty() ? 0.0 : *std::max_element(steep_errors.begin(), steep_errors.end());
  return score;
}

std::optional<ScoredProbe> scoredProbe(const GroundTruth& truth, LabelId leaf, const ProbeAttempt& attempt) {
  if (attempt.outcome != ProbeOutcome::kProbed || !attempt.angle_error_deg) return std::nullopt;
  const SurfaceQuery at = truth.closest(attempt.target_m, kOnLeafToleranceM);
  if (!at.found) return std::nullopt;
  const Eigen::Vector3d n = truth.footprintNormal(at.point, at.normal, at.label, kFootprintRadiusM);
  return ScoredProbe{leaf, std::acos(std::min(std::abs(n.z()), 1.0)) * 180.0 / M_PI, *attempt.angle_error_deg};
}

std::function<void(const PlantResult&)> coverageCollector(JobCoverageInput& coverage,
                                                          std::function<void(const PlantResult&)> observer) {
  return [&coverage, observer = std::move(observer)](const PlantResult& plant) {
    if (const auto& cloud = plant.segmentation.cloud) {
      for (const auto& p : *cloud) coverage.scan_points.emplace_back(p.x, p.y, p.z);
    }
    for (const ProbeTarget& c : plant.segmentation.candidates) coverage.candidate_positions.push_back(c.position);
    if (observer) observer(plant);
  };
}

}  // namespace leaf_probe
