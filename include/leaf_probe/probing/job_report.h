// The summary of a probing job in the form of the paper's results: plants, segments found and probed, planning
// stage times (median, p95, mean), tool and elbow travel, probing errors, collisions; as text and as JSON.
#pragma once

#include <string>

#include "leaf_probe/common/result.h"
#include "leaf_probe/probing/probe_job.h"

namespace leaf_probe {

/// Independent audit of what was executed (in simulation: against the true scene surfaces).
struct JobAudit {
  size_t paths = 0;
  size_t samples = 0;
  size_t colliding_paths = 0;
  double hardware_seconds = 0.0;  ///< wall time of the whole run
};

struct Distribution {
  size_t count = 0;
  double median = 0.0, p95 = 0.0, mean = 0.0, max = 0.0;
};
Distribution distributionOf(std::vector<double> values);

std::string formatJobReport(const ProbeJobSummary& summary, const JobAudit& audit, const std::string& scene,
                            const std::string& probe);
/// `extra_fields`: further top-level members, already JSON (`"key": value, ...`), e.g. the calibration and world.
Status writeJobSummaryJson(const ProbeJobSummary& summary, const JobAudit& audit, const std::string& path,
                           const std::string& extra_fields = "");

}  // namespace leaf_probe
