#include "leaf_probe/study/migrations.h"

#include <sqlite3.h>

#include "sqlite_statement.h"

namespace leaf_probe::study {

namespace {

// Version 1: the first schema (study_db.h documents every column). Foreign keys reference integer row ids; the
// CHECKs keep a hand-written or buggy writer from storing what readers cannot interpret.
constexpr char kSchemaV1[] = R"sql(
CREATE TABLE study (
  id INTEGER PRIMARY KEY CHECK (id = 1),
  chamber TEXT NOT NULL CHECK (chamber <> ''),
  created_utc TEXT NOT NULL
);
CREATE TABLE plants (
  id INTEGER PRIMARY KEY,
  label TEXT NOT NULL UNIQUE CHECK (label <> ''),
  species TEXT NOT NULL DEFAULT '',
  pot_x_m REAL NOT NULL, pot_y_m REAL NOT NULL, pot_z_m REAL NOT NULL
);
CREATE TABLE jobs (
  id INTEGER PRIMARY KEY,
  job_id TEXT NOT NULL UNIQUE CHECK (job_id <> ''),
  config_hash TEXT NOT NULL DEFAULT '',
  started_utc TEXT NOT NULL,
  ended_utc TEXT,
  status TEXT NOT NULL CHECK (status <> ''),
  summary_json TEXT CHECK (summary_json IS NULL OR json_valid(summary_json))
);
CREATE TABLE leaves (
  id INTEGER PRIMARY KEY,
  plant_id INTEGER NOT NULL REFERENCES plants(id),
  first_seen_job INTEGER NOT NULL REFERENCES jobs(id),
  last_seen_job INTEGER NOT NULL REFERENCES jobs(id),
  status TEXT NOT NULL CHECK (status IN ('active', 'missing'))
);
CREATE INDEX leaves_by_plant ON leaves(plant_id);
CREATE TABLE observations (
  id INTEGER PRIMARY KEY,
  job INTEGER NOT NULL REFERENCES jobs(id),
  leaf_id INTEGER NOT NULL REFERENCES leaves(id),
  plant_id INTEGER NOT NULL REFERENCES plants(id),
  segment_id INTEGER NOT NULL,
  centroid_x_m REAL NOT NULL, centroid_y_m REAL NOT NULL, centroid_z_m REAL NOT NULL,
  normal_x REAL NOT NULL, normal_y REAL NOT NULL, normal_z REAL NOT NULL,
  area_m2 REAL NOT NULL CHECK (area_m2 >= 0),
  UNIQUE (job, leaf_id)
);
CREATE INDEX observations_by_plant ON observations(plant_id, job);
CREATE INDEX observations_by_leaf ON observations(leaf_id);
CREATE TABLE attempts (
  id INTEGER PRIMARY KEY,
  job INTEGER NOT NULL REFERENCES jobs(id),
  plant_id INTEGER NOT NULL REFERENCES plants(id),
  leaf_id INTEGER REFERENCES leaves(id),
  segment_id INTEGER NOT NULL,
  candidate_id INTEGER NOT NULL,
  target_x_m REAL, target_y_m REAL, target_z_m REAL,
  normal_x REAL, normal_y REAL, normal_z REAL,
  outcome TEXT NOT NULL CHECK (outcome <> ''),
  reason TEXT NOT NULL DEFAULT '',
  time_utc TEXT NOT NULL,
  position_error_m REAL,
  angle_error_deg REAL
);
CREATE INDEX attempts_by_job ON attempts(job);
CREATE INDEX attempts_by_leaf ON attempts(leaf_id);
CREATE TABLE measurements (
  id INTEGER PRIMARY KEY,
  attempt_id INTEGER NOT NULL UNIQUE REFERENCES attempts(id),
  instrument TEXT NOT NULL CHECK (instrument <> ''),
  x_unit TEXT NOT NULL DEFAULT '',
  y_unit TEXT NOT NULL DEFAULT '',
  point_count INTEGER NOT NULL CHECK (point_count >= 0),
  x_values BLOB NOT NULL CHECK (length(x_values) = 8 * point_count),
  y_values BLOB NOT NULL CHECK (length(y_values) = 8 * point_count),
  raw_path TEXT NOT NULL DEFAULT '',
  time_utc TEXT NOT NULL
);
CREATE TABLE measurement_scalars (
  measurement_id INTEGER NOT NULL REFERENCES measurements(id),
  name TEXT NOT NULL CHECK (name <> ''),
  value REAL,
  PRIMARY KEY (measurement_id, name)
);
)sql";

// Version 2: each job's scan of each plant (base_link points, little-endian float32 x, y, z) and, per observation,
// which of those points formed the leaf (little-endian int32 indices; NULL: not recorded), so that the next job can
// register its scan to this one and match leaves by their points. ALTER TABLE keeps every version-1 row.
constexpr char kSchemaV2[] = R"sql(
CREATE TABLE plant_scans (
  id INTEGER PRIMARY KEY,
  job INTEGER NOT NULL REFERENCES jobs(id),
  plant_id INTEGER NOT NULL REFERENCES plants(id),
  point_count INTEGER NOT NULL CHECK (point_count >= 0),
  points BLOB NOT NULL CHECK (typeof(points) = 'blob' AND length(points) = 12 * point_count),
  UNIQUE (job, plant_id)
);
CREATE INDEX plant_scans_by_plant ON plant_scans(plant_id);
ALTER TABLE observations ADD COLUMN point_indices BLOB
  CHECK (point_indices IS NULL OR (typeof(point_indices) = 'blob' AND length(point_indices) % 4 = 0));
)sql";

}  // namespace

std::vector<MigrationStep> schemaMigrations() { return {{1, kSchemaV1}, {2, kSchemaV2}}; }

Result<int> userVersion(sqlite3* db) {
  detail::Statement q(db, "PRAGMA user_version");
  if (!q.next()) {
    Status s = q.status("reading the schema version");
    return Error{s.ok() ? "reading the schema version: no answer" : s.error()};
  }
  return static_cast<int>(q.int64(0));
}

Result<int> applyMigrations(sqlite3* db, const std::vector<MigrationStep>& steps) {
  for (size_t i = 1; i < steps.size(); ++i) {
    if (steps[i].to_version <= steps[i - 1].to_version) {
      return Error{"migration steps out of order: version " + std::to_string(steps[i].to_version) + " after " +
                   std::to_string(steps[i - 1].to_version)};
    }
  }
  const int latest = steps.empty() ? 0 : steps.back().to_version;
  detail::Transaction transaction(db);
  // Taken before reading user_version, so two processes cannot both migrate from the same version.
  if (Status s = transaction.begin(detail::Transaction::Kind::kWrite); !s) return Error{s.error()};
  auto version = userVersion(db);
  if (!version) return Error{version.error()};
  if (*version > latest) {
    return Error{"schema version " + std::to_string(*version) + " is newer than this leaf_probe's " +
                 std::to_string(latest) + "; use a newer leaf_probe"};
  }
  if (*version == latest) return latest;  // nothing to do; the transaction rolls back harmlessly
  for (const MigrationStep& step : steps) {
    if (step.to_version <= *version) continue;
    if (Status s = detail::exec(db, step.sql); !s) {
      return Error{"migration to schema version " + std::to_string(step.to_version) + " failed: " + s.error()};
    }
  }
  if (Status s = detail::exec(db, "PRAGMA user_version = " + std::to_string(latest)); !s) return Error{s.error()};
  if (Status s = transaction.commit(); !s) return Error{s.error()};
  return latest;
}

}  // namespace leaf_probe::study
