// Issue 24's figures, scored against the true scene (simulation only): how much of the true leaves the job's scans
// saw, which true leaves over a size got a probing candidate and a probe, and the angle error of the probes on steep
// leaves. The job never sees this; it is filled into JobAudit::leaf_coverage for the summary.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <vector>

#include "leaf_probe/probing/job_events.h"
#include "leaf_probe/probing/job_report.h"
#include "leaf_probe/sim/ground_truth.h"
#include "leaf_probe/sim/scene.h"

namespace leaf_probe {

struct LeafCoverageRules {
  double min_leaf_area_m2 = 10e-4;  ///< issue 24: leaves over 10 cm^2
  double seen_within_m = 0.003;     ///< a true leaf sample with a scan point this close is seen (scans: 1 mm grid)
  double sample_spacing_m = 0.002;  ///< true leaf surfaces are sampled this densely for the seen area
  double on_leaf_m = 0.005;         ///< a candidate this close to a true leaf is on it (kOnLeafToleranceM)
  double steep_slant_deg = 45.0;
};

/// One probe as the simulation scored it: the true leaf under the tip, the slant of its true footprint normal from
/// vertical, and the probe's angle error.
struct ScoredProbe {
  LabelId leaf = 0;
  double slant_deg = 0.0;
  double angle_error_deg = 0.0;
};

/// What the job produced that the score looks at: every plant's scan (the clouds it segmented), every probing
/// candidate's position, and its probes.
struct JobCoverageInput {
  std::vector<Eigen::Vector3d> scan_points;
  std::vector<Eigen::Vector3d> candidate_positions;
  std::vector<ScoredProbe> probes;
};

LeafCoverageScore scoreLeafCoverage(const Scene& scene, const GroundTruth& truth, const JobCoverageInput& job,
                                    const LeafCoverageRules& rules = {});

/// A probed attempt's entry: `leaf` the true leaf under the true tip, the slant of the true footprint at its target.
/// Nothing for an attempt not probed, not scored (no angle error) or whose target is on no true leaf.
std::optional<ScoredProbe> scoredProbe(const GroundTruth& truth, LabelId leaf, const ProbeAttempt& attempt);

/// The job's plant_segmented hook that gathers what the score needs of each plant (its scan: the cloud segmented, and
/// its candidates), then calls `observer`. Both paths use it: in process and over ROS (sim_coordinator).
std::function<void(const PlantResult&)> coverageCollector(JobCoverageInput& coverage,
                                                          std::function<void(const PlantResult&)> observer);

}  // namespace leaf_probe
