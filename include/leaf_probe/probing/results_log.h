// The results folder of a probing job: one CSV row per probe attempt, appended and flushed as soon as the
// attempt ends, so a job that is interrupted keeps everything recorded so far and can resume where it stopped.
#pragma once

#include <fstream>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Core>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/types.h"
#include "leaf_probe/common/utc_time.h"
#include "leaf_probe/probing/instrument_reading.h"

namespace leaf_probe {

/// kInstrumentFailed: the arm reached the pose but the instrument timed out or answered malformed (the arm
/// retreated; the job went on).
enum class ProbeOutcome { kProbed, kUnreachable, kNoPath, kExecutionFailed, kSkipped, kInstrumentFailed };
const char* toString(ProbeOutcome outcome);
std::optional<ProbeOutcome> probeOutcomeFromString(const std::string& text);

struct PlanningStageTimes {
  double connect_ms = 0.0;
  double search_ms = 0.0;
  double smoothing_ms = 0.0;
  double total_ms = 0.0;
};

struct ProbeAttempt {
  int plant_id = 0;
  int segment_id = 0;
  int candidate_id = 0;  ///< index of the candidate within its plant
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  std::optional<JointVector> joint_goal;
  ProbeOutcome outcome = ProbeOutcome::kSkipped;
  std::string reason;
  PlanningStageTimes planning;
  double tool_travel_m = 0.0;   ///< path length of the flange origin
  double elbow_travel_m = 0.0;  ///< path length of the elbow (DH frame 3 origin)
  /// Estimated duration of the move to the probing pose (planned path + final approach; planning/motion_time.h).
  double motion_s = 0.0;
  std::string long_move;  ///< why the move is longer than the job's long_move_m; empty when it is not
  /// Against simulator ground truth when available: |tip-to-leaf distance - stand-off| and the angle between the
  /// probe axis and the required direction.
  std::optional<double> position_error_m;
  std::optional<double> angle_error_deg;
  /// Which job wrote the row: the probe used and a hash of the job's identity (world, probe, plant count,
  /// configuration; job_identity.yaml holds the values). Set by ResultsLog when empty.
  std::string probe;
  std::string job_id;
  /// The study's stable id of the leaf the segment is (-1: no study, or not identified).
  int64_t leaf_id = -1;
  /// When the attempt ended, ISO 8601 UTC (set by ResultsLog when empty).
  std::string time_utc;
  /// Simulation only: the true leaf (ground-truth label) under the true tip when the instrument read, to prove
  /// that a reading stored for a leaf came from that leaf. Empty on the robot.
  std::string true_leaf;
  /// The instrument's reading (probed attempts with an instrument; not in the CSV: measurements.csv, the study).
  std::optional<InstrumentReading> reading;

  /// Identifies the target across runs (for resuming).
  std::tuple<int, int, int> key() const { return {plant_id, segment_id, candidate_id}; }
};

/// What every row of a job's log is stamped with (ProbeAttempt::probe, job_id).
struct JobRowIdentity {
  std::string probe;
  std::string job_id;
};

class ResultsLog {
 public:
  /// Opens (creating the folder) `<dir>/probe_attempts.csv`. With `resume`, rows already there are read back and
  /// kept; otherwise an existing file is an error (nothing is ever overwritten).
  static Result<ResultsLog> open(const std::string& dir, bool resume, JobRowIdentity identity = {});

  /// Appends one row (stamped with the log's identity where the attempt has none) and flushes it to disk; its
  /// reading, if it holds data, goes to `<dir>/measurements.csv` (long format: one row per scalar and per spectrum
  /// sample), and then to the mirror (the study), whose failure is the append's.
  Status append(const ProbeAttempt& attempt);
  /// Also writes every appended attempt there (StudyRecorder::record); unset: nowhere else.
  void setMirror(std::function<Status(const ProbeAttempt&)> mirror) { mirror_ = std::move(mirror); }

  /// Attempts recorded so far, including those read back on resume (the first earlierRows() of them).
  const std::vector<ProbeAttempt>& attempts() const { return attempts_; }
  size_t earlierRows() const { return earlier_rows_; }
  /// True if this run recorded the attempt's (plant, segment, candidate) already. Rows of an earlier run do not count:
  /// a resumed job scans again and numbers its segments anew; ProbingStage places those rows by where they were
  /// taken.
  bool done(const ProbeAttempt& attempt) const { return done_.count(attempt.key()) > 0; }
  const std::string& path() const { return path_; }

  /// Parses a CSV written by append(); exposed for tools and tests.
  static Result<std::vector<ProbeAttempt>> readCsv(const std::string& path);
  /// True for the first line of a probe attempts file of this or an earlier version (what readCsv reads).
  static bool isAttemptsHeader(const std::string& first_line);

 private:
  Status appendReading(const ProbeAttempt& attempt);

  std::string path_;
  JobRowIdentity identity_;
  std::ofstream out_;
  std::ofstream readings_;  ///< measurements.csv, opened at the first reading with data
  std::function<Status(const ProbeAttempt&)> mirror_;
  std::vector<ProbeAttempt> attempts_;
  size_t earlier_rows_ = 0;
  std::set<std::tuple<int, int, int>> done_;  // this run's rows only
};

}  // namespace leaf_probe
