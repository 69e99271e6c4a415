// StudyDb's private state and helpers shared by the files of src/study (not installed).
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/study/study_db.h"
#include "sqlite_statement.h"

namespace leaf_probe::study {

/// The columns readObservations() expects, in its order.
constexpr char kObservationColumns[] =
    "SELECT j.job_id, o.leaf_id, o.plant_id, o.segment_id, o.centroid_x_m, o.centroid_y_m, o.centroid_z_m, "
    "o.normal_x, o.normal_y, o.normal_z, o.area_m2, o.point_indices FROM observations o JOIN jobs j ON j.id = o.job";

struct StudyDb::Impl {
  sqlite3* db = nullptr;
  int lock_fd = -1;  // the writer lock (kWrite only)
  std::string path;
  std::string chamber;
  Mode mode = Mode::kWrite;
  int schema_version = 0;

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
  ~Impl();

  /// An error prefixed with the study's path.
  Error fail(const std::string& message) const;
  Status requireWritable() const;
  Status requirePlant(int64_t plant_id) const;
  Status requireJson(const std::string& json, const std::string& what) const;
  Result<int64_t> jobRowId(const std::string& job_id) const;
  /// The plant of a leaf; an unknown leaf is an error.
  Result<int64_t> leafPlant(int64_t leaf_id) const;
  /// The point count of the job's scan of the plant; nullopt when the job has none.
  Result<std::optional<int64_t>> scanPointCount(int64_t job_row, int64_t plant_id) const;
  /// Inside the caller's transaction.
  Status markSeen(int64_t leaf_id, const std::string& job_id);
  /// Attempts (with measurement and scalars) matching `where`, which binds ?1 (and ?2 when key_b is given).
  Result<std::vector<StoredAttempt>> readAttempts(const char* where, int64_t key_a, std::optional<int64_t> key_b) const;
  static std::vector<ObservationRecord> readObservations(detail::Statement& q);
};

/// Values as little-endian IEEE-754 float64, 8 bytes each (the measurements' x_values/y_values BLOBs).
std::vector<unsigned char> encodeFloat64(const std::vector<double>& values);
std::vector<double> decodeFloat64(const std::vector<unsigned char>& bytes);
/// Points as little-endian IEEE-754 float32 x, y, z, 12 bytes each (plant_scans.points).
std::vector<unsigned char> encodePoints(const std::vector<Eigen::Vector3f>& points);
std::vector<Eigen::Vector3f> decodePoints(const std::vector<unsigned char>& bytes);
/// Little-endian int32, 4 bytes each (observations.point_indices).
std::vector<unsigned char> encodeInt32(const std::vector<int32_t>& values);
std::vector<int32_t> decodeInt32(const std::vector<unsigned char>& bytes);

}  // namespace leaf_probe::study
