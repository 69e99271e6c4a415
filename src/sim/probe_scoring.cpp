#include "leaf_probe/sim/probe_scoring.h"

#include <cmath>

namespace leaf_probe {

void scoreAgainstGroundTruth(ProbeAttempt& attempt, const Isometry& T_base_flange,
                             const Eigen::Vector3d& tip_in_flange_m, const ProbeSpec& spec, const GroundTruth& truth) {
  const SurfaceQuery leaf = truth.closest(attempt.target_m, kOnLeafToleranceM);
  if (!leaf.found) {
    attempt.reason += "; target is not on a true leaf";
    return;
  }
  // A probe sees its footprint, not one facet of the simulated leaf sheet.
  Eigen::Vector3d leaf_normal = truth.footprintNormal(leaf.point, leaf.normal, leaf.label, kFootprintRadiusM);
  const Eigen::Vector3d tip = T_base_flange * tip_in_flange_m;
  // A leaf sheet has two faces and the mesh's winding says nothing about which one is up (a twisted maize leaf
  // turns its underside to the sky): score against the face the probe points at.
  const Eigen::Vector3d axis = T_base_flange.linear().col(2);
  if (axis.dot(leaf_normal) > 0.0) leaf_normal = -leaf_normal;
  // Distance from the tip along the probe axis to the true leaf plane at the target.
  const double cos_axis_normal = -axis.dot(leaf_normal);
  const double along_axis_m = (tip - leaf.point).dot(leaf_normal) / std::max(cos_axis_normal, 1e-9);
  attempt.position_error_m = std::abs(along_axis_m - spec.standoff_m);
  const double required_tilt_deg = 90.0 - spec.approach_angle_deg;
  const double tilt_deg = std::acos(std::clamp(cos_axis_normal, -1.0, 1.0)) * 180.0 / M_PI;
  attempt.angle_error_deg = std::abs(tilt_deg - required_tilt_deg);
}

}  // namespace leaf_probe
