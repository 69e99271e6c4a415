// The summary of a probing job in the form of the paper's results: plants, segments found and probed, planning
// stage times (median, p95, mean), tool and elbow travel, probing errors, collisions; as text and as JSON.
#pragma once

#include <string>
#include <vector>

#include "leaf_probe/common/json.h"
#include "leaf_probe/common/result.h"
#include "leaf_probe/probing/probe_job.h"

namespace leaf_probe {

/// How much of the true leaves a job saw and reached: scored against the scene in simulation (issue 24's figures);
/// `scored` stays false elsewhere. The leaves counted are those over `min_leaf_area_m2`.
struct LeafCoverageScore {
  bool scored = false;
  double min_leaf_area_m2 = 0.0;
  size_t leaves = 0;                 ///< true leaves over min_leaf_area_m2
  size_t leaves_with_candidate = 0;  ///< of them, with a probing candidate on them
  size_t leaves_probed = 0;          ///< of them, probed (the true leaf under the true tip)
  double leaf_area_m2 = 0.0;         ///< every true leaf's area (one side of the sheet)
  double leaf_area_seen_m2 = 0.0;    ///< of it, with a scan point within seen_within_m
  double seen_within_m = 0.0;
  /// Probes on leaves slanted more than steep_slant_deg from horizontal (the true footprint normal): count, median
  /// and largest angle error.
  double steep_slant_deg = 45.0;
  size_t steep_probes = 0;
  double steep_angle_error_median_deg = 0.0;
  double steep_angle_error_max_deg = 0.0;
};

/// Independent audit of what was executed (in simulation: against the true scene surfaces).
struct JobAudit {
  size_t paths = 0;
  size_t samples = 0;
  size_t colliding_paths = 0;
  double hardware_seconds = 0.0;  ///< wall time of the whole run
  double clock_seconds = 0.0;     ///< the same run on the hardware's clock (0: no clock of its own)
  LeafCoverageScore leaf_coverage;
};

struct Distribution {
  size_t count = 0;
  double median = 0.0, p95 = 0.0, mean = 0.0, max = 0.0;
};
Distribution distributionOf(std::vector<double> values);

std::string formatJobReport(const ProbeJobSummary& summary, const JobAudit& audit, const std::string& scene,
                            const std::string& probe);
/// summary.json's content. `extra_fields`: an object whose members are added at the top level, e.g. the calibration
/// and world (worldSummaryJson).
Json jobSummaryJson(const ProbeJobSummary& summary, const JobAudit& audit, const Json& extra_fields = Json::object());
/// jobSummaryJson written to `path` (jsonText: NaN and Inf as null).
Status writeJobSummaryJson(const ProbeJobSummary& summary, const JobAudit& audit, const std::string& path,
                           const Json& extra_fields = Json::object());

/// Which probed moves the outcome table (and scripts/report) flag: tool or elbow travel above `median_factor` times
/// the median over the probed moves, or above `absolute_m`.
struct OutlierRule {
  double median_factor = 3.0;
  double absolute_m = 2.0;
};

/// Per attempt (same order), why it is an outlier under `rule` ("tool 6.40 m > 2 m"), or empty.
std::vector<std::string> outlierFlags(const std::vector<ProbeAttempt>& attempts, const OutlierRule& rule = {});

/// The attempt's reason in a few words for a table ("direct, 2 waypoints", "goal not connected", "no IK solution").
std::string shortReason(const ProbeAttempt& attempt);

/// One row per attempt, in log order (row k is line k + 1 of probe_attempts.csv): plant, segment, candidate,
/// outcome, short reason, planning ms, tool and elbow travel, probing errors, outlier flag; headed by the rule.
std::string formatOutcomeTable(const std::vector<ProbeAttempt>& attempts, const OutlierRule& rule = {});

/// The terminal line for one finished leaf segment: progress k/N, the segment's outcome (probed / blocked: a pose
/// but no collision-free path / unreachable: no collision-free pose), candidates tried of those available, and the
/// probing time elapsed and (extrapolated) remaining. `rows`: the attempts this run recorded for the segment;
/// `probed`: the segment counts as probed (maybe by an earlier run on resume).
std::string formatSegmentProgress(size_t k, size_t n, int plant_id, int segment_id,
                                  const std::vector<ProbeAttempt>& rows, size_t candidates, bool probed,
                                  double elapsed_s);

/// The rule and one line per flagged row (for the terminal and the head of summary.txt).
std::string formatOutliers(const std::vector<ProbeAttempt>& attempts, const OutlierRule& rule = {});

}  // namespace leaf_probe
