// Scores a probe attempt against the simulator's ground truth: how far the tip is from its required stand-off
// along the probe axis to the true leaf surface, and how far the probe axis is from the required angle to it.
#pragma once

#include "leaf_probe/common/types.h"
#include "leaf_probe/probing/probe_spec.h"
#include "leaf_probe/probing/results_log.h"
#include "leaf_probe/sim/ground_truth.h"

namespace leaf_probe {

/// Largest distance between a candidate target and the true leaf surface for it to count as lying on a leaf.
constexpr double kOnLeafToleranceM = 0.005;
/// Radius of the probe's footprint over which the true leaf normal is averaged.
constexpr double kFootprintRadiusM = 0.006;

/// Fills attempt.position_error_m and angle_error_deg from where the probe really was: the true flange pose at the
/// measurement and the true tip (the world's, not the pipeline's calibration). Leaves both empty (and says so in
/// the reason) when the target is not on a true leaf.
void scoreAgainstGroundTruth(ProbeAttempt& attempt, const Isometry& T_base_flange_true,
                             const Eigen::Vector3d& tip_in_flange_true_m, const ProbeSpec& spec,
                             const GroundTruth& truth);

}  // namespace leaf_probe
