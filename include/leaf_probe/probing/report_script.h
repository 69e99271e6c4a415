// Runs scripts/report (Python 3 + matplotlib) on a results folder: report.html and the figures. The job calls it at
// the end; a report that cannot be made is a warning for the caller, never a failed job.
#pragma once

#include <string>

#include "leaf_probe/common/result.h"

namespace leaf_probe {

/// Exit status of scripts/report when matplotlib or numpy cannot be imported.
constexpr int kReportMissingLibraryExit = 3;

/// Runs `python script results_dir --tables-only`, its stdout and stderr going to `<results_dir>/report.log`. Returns
/// what it printed (Table 4 and Table 5, ours next to the paper's) or why there is no report.
Result<std::string> runReportScript(const std::string& script, const std::string& results_dir,
                                    const std::string& python = "/usr/bin/python3");

}  // namespace leaf_probe
