// A study: one SQLite file per chamber that holds its plants, leaves, jobs, observations, probing attempts and
// measurements over weeks (docs/architecture.md section 10, docs/study.md). ROS-free; every expected failure is a
// value.
//
// Schema (version kSchemaVersion, PRAGMA user_version; PRAGMA application_id = kApplicationId). Times are ISO-8601
// UTC text ("2024-05-01T08:30:00Z", fractional seconds allowed); lengths in metres; a NULL real is "not known".
//   study         one row: chamber (the chamber or scene name the study belongs to), created_utc
//   plants        id, label (unique, the user's name for the pot), species, pot_x_m, pot_y_m, pot_z_m (base_link;
//                 updated when the pot moves)
//   jobs          id, job_id (unique text), config_hash, started_utc, ended_utc (NULL while running),
//                 status ("running" until ended), summary_json (NULL or valid JSON)
//   leaves        id (the stable leaf id), plant_id, first_seen_job, last_seen_job (-> jobs.id),
//                 status ('active' | 'missing'); a leaf is never deleted
//   observations  one per (job, leaf): id, job, leaf_id, plant_id, segment_id (that job's segment number),
//                 centroid_x_m.., normal_x.. (unit), area_m2, point_indices (v2; BLOB of little-endian int32:
//                 the points of that job's plant_scans row of the plant that formed the leaf; NULL: not recorded)
//   plant_scans   (v2) at most one per (job, plant): id, job, plant_id, point_count, points (BLOB: point_count
//                 x, y, z little-endian IEEE-754 float32, base_link metres), for registering the next job's scan
//   attempts      one per probing attempt: id, job, plant_id, leaf_id (NULL: no stable leaf), segment_id,
//                 candidate_id, target_x_m.., normal_x.., outcome, reason, time_utc, position_error_m and
//                 angle_error_deg (NULL unless scored in simulation)
//   measurements  at most one per attempt, written in the attempt's transaction: id, attempt_id (unique),
//                 instrument, x_unit, y_unit, point_count, x_values, y_values (BLOB: point_count little-endian
//                 IEEE-754 float64 each), raw_path, time_utc
//   measurement_scalars  measurement_id, name, value (NULL for NaN); one row per named scalar
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/common/utc_time.h"

namespace leaf_probe::study {

/// The schema this code writes; older files are migrated when opened for writing, newer ones are refused.
constexpr int kSchemaVersion = 2;
/// PRAGMA application_id of a study file ("LPst"): tells a study from any other SQLite file.
constexpr int32_t kApplicationId = 0x4C507374;

enum class Mode { kRead, kWrite };
enum class LeafStatus { kActive, kMissing };

struct PlantRecord {
  int64_t id = 0;                                            // 0 in upsertPlant: found by label, or new
  std::string label;                                         // unique, non-empty
  std::string species;                                       // may be empty
  Eigen::Vector3d pot_position_m = Eigen::Vector3d::Zero();  // base_link
};

struct LeafRecord {
  int64_t id = 0;  // stable across jobs
  int64_t plant_id = 0;
  std::string first_seen_job;  // job_id text
  std::string last_seen_job;
  LeafStatus status = LeafStatus::kActive;
};

struct JobRecord {
  std::string job_id;  // unique per job
  std::string config_hash;
  std::string started_utc;
  std::string ended_utc;  // empty while running
  std::string status = "running";
  std::string summary_json;  // empty or valid JSON
};

struct ObservationRecord {
  std::string job_id;
  int64_t leaf_id = 0;
  int64_t plant_id = 0;  // filled from the leaf on write
  int segment_id = -1;   // the job's own segment number
  Eigen::Vector3d centroid_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double area_m2 = 0.0;
  // The points of this job's scan of the plant (PlantScanRecord::points_m) that formed the leaf: each in
  // [0, point_count) of that scan. Empty: not recorded (stored as NULL).
  std::vector<int32_t> point_indices;
};

/// One job's scan of one plant: what the next job registers its own scan to (ICP) to re-identify the leaves.
struct PlantScanRecord {
  std::string job_id;
  int64_t plant_id = 0;
  std::vector<Eigen::Vector3f> points_m;  // base_link; stored as float32, so read back bit for bit
};

/// A plant as the latest earlier job left it: its scan and that job's observations of the plant, with the indices
/// of the scan points that formed each leaf.
struct PlantHistory {
  PlantScanRecord scan;
  std::vector<ObservationRecord> observations;  // by leaf id
};

struct AttemptRecord {
  std::string job_id;
  int64_t plant_id = 0;
  std::optional<int64_t> leaf_id;  // none when the segment has no stable leaf
  int segment_id = -1;
  int candidate_id = -1;
  Eigen::Vector3d target_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  // NaN: none
  Eigen::Vector3d normal = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  std::string outcome;  // e.g. "probed", "instrument_failed", "unreachable"; non-empty
  std::string reason;
  std::string time_utc;
  std::optional<double> position_error_m;  // simulation's score only
  std::optional<double> angle_error_deg;
};

struct MeasurementRecord {
  std::string instrument;
  std::string x_unit;            // e.g. "nm"
  std::string y_unit;            // e.g. "counts"
  std::vector<double> x_values;  // same length as y_values (both may be empty)
  std::vector<double> y_values;
  std::vector<std::pair<std::string, double>> scalars;  // unique non-empty names, e.g. {"fv_fm", 0.81}
  std::string raw_path;                                 // may be empty
  std::string time_utc;
};

struct StoredMeasurement {
  int64_t id = 0;
  MeasurementRecord record;
};

struct StoredAttempt {
  int64_t id = 0;
  AttemptRecord record;
  std::optional<StoredMeasurement> measurement;
};

/// One job of a leaf's series: the leaf as seen in that job (if it was) and every attempt made on it.
struct SeriesEntry {
  std::string job_id;
  std::string job_started_utc;
  std::optional<ObservationRecord> observation;
  std::vector<StoredAttempt> attempts;  // in time order
};

/// An open study file. Move-only; closing (destruction) releases the writer's lock.
class StudyDb {
 public:
  /// A new study at `path` (refused if the file exists) for `chamber` (non-empty), opened for writing.
  static Result<StudyDb> create(const std::string& path, const std::string& chamber);
  /// An existing study. `chamber` empty accepts any; otherwise it must equal the study's. kWrite takes the
  /// single-writer lock (refused while another StudyDb, in any process, has the file open for writing) and
  /// migrates an older schema; kRead never changes the file.
  static Result<StudyDb> open(const std::string& path, const std::string& chamber, Mode mode);
  /// open(path, chamber, kWrite) if the file exists, else create(path, chamber).
  static Result<StudyDb> openOrCreate(const std::string& path, const std::string& chamber);

  StudyDb(StudyDb&&) noexcept;
  StudyDb& operator=(StudyDb&&) noexcept;
  ~StudyDb();

  const std::string& path() const;
  const std::string& chamber() const;
  int schemaVersion() const;  // of the file as opened (after migration)

  // --- writing (kWrite only); each call is one transaction ---
  /// Inserts the plant, or updates it (species, pot position) when `plant.id` or its label is known. Returns its id.
  Result<int64_t> upsertPlant(const PlantRecord& plant);
  /// A new stable leaf of `plant_id`, first and last seen in `job_id`. Returns its id.
  Result<int64_t> newLeaf(int64_t plant_id, const std::string& job_id);
  /// The leaf was seen in `job_id`: last_seen_job = job, status active.
  Status markLeafSeen(int64_t leaf_id, const std::string& job_id);
  /// The leaf was not found in this job; it keeps its id and history.
  Status markMissing(int64_t leaf_id);
  Status beginJob(const JobRecord& job);
  Status endJob(const std::string& job_id, const std::string& ended_utc, const std::string& status,
                const std::string& summary_json);
  /// Adds the observation (one per leaf per job) and marks the leaf seen in that job. Point indices must be >= 0
  /// and, when the job already has a scan of the plant, below its point count: store the scan first, then the
  /// observations (a scan added later is refused if it is smaller than the indices already stored).
  Status addObservation(const ObservationRecord& observation);
  /// Stores the job's scan of a plant (one per plant per job; a second is refused, naming the job and plant). The
  /// points must be finite and there must be at least one.
  Status addPlantScan(const PlantScanRecord& scan);
  /// The attempt and its measurement in ONE transaction: both are stored or neither. Returns the attempt's id.
  Result<int64_t> recordAttempt(const AttemptRecord& attempt,
                                const std::optional<MeasurementRecord>& measurement = std::nullopt);

  // --- queries ---
  Result<std::vector<PlantRecord>> plants() const;                                     // by id
  Result<std::vector<LeafRecord>> leaves(std::optional<int64_t> plant_id = {}) const;  // by id
  Result<std::vector<JobRecord>> jobs() const;                                         // by start time
  Result<std::vector<StoredAttempt>> attempts(const std::string& job_id) const;        // by time
  /// Per job (by start time) in which the leaf was observed or probed. An unknown leaf is an error.
  Result<std::vector<SeriesEntry>> series(int64_t leaf_id) const;
  /// The observations of `plant_id` in the latest job (by start time) that observed it; empty if none did.
  Result<std::vector<ObservationRecord>> lastObservations(int64_t plant_id) const;
  /// The scan of `plant_id` of the latest job (by julianday(started_utc), then id) that stored one, with that
  /// job's observations of the plant. With `before_job_id` (e.g. the job now running) only the jobs before it in
  /// that order count, never itself. nullopt when no such job scanned the plant; an unknown plant or job is an error.
  Result<std::optional<PlantHistory>> lastPlantScan(int64_t plant_id, const std::string& before_job_id = "") const;

  /// Tidy CSVs in `dir` (created if missing): plants, leaves, jobs, observations (with leaf_point_count, not the
  /// indices), plant_scans (one row per scan, its point count; not the points), attempts, measurements, scalars (one
  /// row per measurement scalar) and spectra (one row per measurement point) .csv; docs/study.md.
  Status exportCsv(const std::string& dir) const;

 private:
  struct Impl;
  explicit StudyDb(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

using leaf_probe::isIsoUtc;  // common/utc_time.h
using leaf_probe::utcNow;
const char* toString(LeafStatus status);

}  // namespace leaf_probe::study
