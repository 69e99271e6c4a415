#include "leaf_probe/study/study_db.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <limits>
#include <set>

#include "leaf_probe/study/migrations.h"
#include "sqlite_statement.h"
#include "study_internal.h"

namespace leaf_probe::study {

namespace fs = std::filesystem;
using detail::Statement;
using detail::Transaction;

namespace {

// A reader waits this long for a writer's checkpoint instead of failing at once.
constexpr int kBusyTimeoutMs = 5000;
constexpr int kMaxPidDigits = 32;

/// The writer lock beside the study: an flock() that the kernel drops when the holder exits, even by SIGKILL,
/// so a killed job never leaves a stale lock. The file holds the holder's pid, for the refusal message.
std::string lockPath(const std::string& path) { return path + "-lock"; }

Result<int> takeWriterLock(const std::string& path) {
  const std::string lock = lockPath(path);
  const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return Error{path + ": cannot open the writer lock " + lock + ": " + std::strerror(errno)};
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char pid[kMaxPidDigits] = {};
    const ssize_t n = ::pread(fd, pid, sizeof(pid) - 1, 0);
    ::close(fd);
    if (err == EWOULDBLOCK) {
      std::string holder = n > 0 ? std::string(pid, static_cast<size_t>(n)) : std::string("unknown");
      while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
      return Error{path + ": the study is open for writing by another process (pid " + holder +
                   "); a study has one writer at a time"};
    }
    return Error{path + ": cannot lock " + lock + ": " + std::strerror(err)};
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    // The pid is only for the message; the lock itself holds.
  }
  return fd;
}

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

LeafStatus leafStatusFrom(const std::string& text) {
  return text == "missing" ? LeafStatus::kMissing : LeafStatus::kActive;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------------

StudyDb::Impl::~Impl() {
  if (db) sqlite3_close_v2(db);
  if (lock_fd >= 0) ::close(lock_fd);  // releases the flock
}

Error StudyDb::Impl::fail(const std::string& message) const { return Error{path + ": " + message}; }

Status StudyDb::Impl::requireWritable() const {
  if (mode != Mode::kWrite) return fail("opened for reading only");
  return Status::Ok();
}

Result<int64_t> StudyDb::Impl::jobRowId(const std::string& job_id) const {
  Statement q(db, "SELECT id FROM jobs WHERE job_id = ?");
  q.bind(1, job_id);
  if (q.next()) return q.int64(0);
  if (q.failed()) return fail(q.status("looking up job").error());
  return fail("unknown job '" + job_id + "' (beginJob first)");
}

Result<int64_t> StudyDb::Impl::leafPlant(int64_t leaf_id) const {
  Statement q(db, "SELECT plant_id FROM leaves WHERE id = ?");
  q.bind(1, leaf_id);
  if (q.next()) return q.int64(0);
  if (q.failed()) return fail(q.status("looking up leaf").error());
  return fail("unknown leaf " + std::to_string(leaf_id));
}

Status StudyDb::Impl::requirePlant(int64_t plant_id) const {
  Statement q(db, "SELECT 1 FROM plants WHERE id = ?");
  q.bind(1, plant_id);
  if (q.next()) return Status::Ok();
  if (q.failed()) return fail(q.status("looking up plant").error());
  return fail("unknown plant " + std::to_string(plant_id));
}

// ---------------------------------------------------------------------------------------------------------------

StudyDb::StudyDb(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
StudyDb::StudyDb(StudyDb&&) noexcept = default;
StudyDb& StudyDb::operator=(StudyDb&&) noexcept = default;
StudyDb::~StudyDb() = default;

const std::string& StudyDb::path() const { return impl_->path; }
const std::string& StudyDb::chamber() const { return impl_->chamber; }
int StudyDb::schemaVersion() const { return impl_->schema_version; }

Result<StudyDb> StudyDb::create(const std::string& path, const std::string& chamber) {
  if (chamber.empty()) return Error{path + ": a study needs a chamber name"};
  std::error_code ec;
  if (fs::exists(path, ec)) return Error{path + ": already exists (open it, or choose another file)"};
  auto lock = takeWriterLock(path);
  if (!lock) return Error{lock.error()};
  auto impl = std::make_unique<Impl>();
  impl->lock_fd = *lock;
  impl->path = path;
  // Built under a temporary name and linked into place when complete, so a process killed while creating leaves
  // either no study or a whole one, never a file that is half a study.
  const std::string building = path + ".creating-" + std::to_string(::getpid());
  fs::remove(building, ec);
  auto build = [&]() -> Status {
    sqlite3* db = nullptr;
    const int rc = sqlite3_open_v2(building.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
    std::unique_ptr<sqlite3, int (*)(sqlite3*)> owner(db, sqlite3_close_v2);
    if (rc != SQLITE_OK) return Error{"cannot create " + building + ": " + sqlite3_errstr(rc)};
    if (Status s = detail::exec(db, "PRAGMA journal_mode = WAL"); !s) return s;
    auto version = applyMigrations(db, schemaMigrations());
    if (!version) return Error{version.error()};
    Transaction t(db);
    if (Status s = t.begin(Transaction::Kind::kWrite); !s) return s;
    if (Status s = detail::exec(db, "PRAGMA application_id = " + std::to_string(kApplicationId)); !s) return s;
    Statement insert(db, "INSERT INTO study (id, chamber, created_utc) VALUES (1, ?, ?)");
    insert.bind(1, chamber).bind(2, utcNow());
    if (Status s = insert.run("recording the chamber"); !s) return s;
    return t.commit();
  };
  Status built = build();
  if (built) {
    // link() fails if `path` appeared meanwhile: never replace someone's file.
    if (::link(building.c_str(), path.c_str()) != 0)
      built = Error{std::string("cannot create: ") + std::strerror(errno)};
  }
  fs::remove(building, ec);
  fs::remove(building + "-wal", ec);
  fs::remove(building + "-shm", ec);
  if (!built) return impl->fail(built.error());
  ::close(impl->lock_fd);  // open() takes it again
  impl->lock_fd = -1;
  impl.reset();
  return open(path, chamber, Mode::kWrite);
}

Result<StudyDb> StudyDb::open(const std::string& path, const std::string& chamber, Mode mode) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return Error{path + ": no such study file"};
  if (!fs::is_regular_file(path, ec)) return Error{path + ": not a study (not a regular file)"};
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->mode = mode;
  if (mode == Mode::kWrite) {
    auto lock = takeWriterLock(path);
    if (!lock) return Error{lock.error()};
    impl->lock_fd = *lock;
  }
  const int flags = mode == Mode::kWrite ? SQLITE_OPEN_READWRITE : SQLITE_OPEN_READONLY;
  const int rc = sqlite3_open_v2(path.c_str(), &impl->db, flags, nullptr);
  if (rc != SQLITE_OK) return impl->fail(std::string("cannot open: ") + sqlite3_errstr(rc));
  sqlite3_busy_timeout(impl->db, kBusyTimeoutMs);
  sqlite3_extended_result_codes(impl->db, 1);

  Statement app(impl->db, "PRAGMA application_id");
  if (!app.next()) {
    // Any non-SQLite file ends here ("file is not a database").
    return impl->fail("not a study (" + app.status("not an SQLite database").error() + ")");
  }
  if (app.int64(0) != kApplicationId) {
    return impl->fail("not a leaf_probe study (an SQLite file with application_id " + std::to_string(app.int64(0)) +
                      ")");
  }
  auto version = userVersion(impl->db);
  if (!version) return impl->fail(version.error());
  if (*version > kSchemaVersion) {
    return impl->fail("schema version " + std::to_string(*version) + " is newer than this leaf_probe's " +
                      std::to_string(kSchemaVersion) + "; use a newer leaf_probe");
  }
  if (mode == Mode::kWrite) {
    for (const char* pragma : {"PRAGMA foreign_keys = ON", "PRAGMA journal_mode = WAL",
                               // FULL: a committed attempt survives a power cut too, not only a killed process.
                               "PRAGMA synchronous = FULL"}) {
      if (Status s = detail::exec(impl->db, pragma); !s) return impl->fail(s.error());
    }
    auto migrated = applyMigrations(impl->db, schemaMigrations());
    if (!migrated) return impl->fail(migrated.error());
    version = *migrated;
  } else if (*version < kSchemaVersion) {
    return impl->fail("schema version " + std::to_string(*version) + " is older than this leaf_probe's " +
                      std::to_string(kSchemaVersion) + "; open it for writing once to migrate it");
  }
  impl->schema_version = *version;

  Statement q(impl->db, "SELECT chamber FROM study WHERE id = 1");
  if (!q.next()) return impl->fail("not a study (" + q.status("no chamber recorded").error() + ")");
  impl->chamber = q.text(0);
  if (!chamber.empty() && chamber != impl->chamber) {
    return impl->fail("the study belongs to chamber '" + impl->chamber + "', not '" + chamber + "'");
  }
  return StudyDb(std::move(impl));
}

Result<StudyDb> StudyDb::openOrCreate(const std::string& path, const std::string& chamber) {
  std::error_code ec;
  if (fs::exists(path, ec)) return open(path, chamber, Mode::kWrite);
  return create(path, chamber);
}

// --- writing ---------------------------------------------------------------------------------------------------

Result<int64_t> StudyDb::upsertPlant(const PlantRecord& plant) {
  if (Status s = impl_->requireWritable(); !s) return Error{s.error()};
  if (plant.label.empty()) return impl_->fail("a plant needs a label");
  if (!finite(plant.pot_position_m)) return impl_->fail("plant '" + plant.label + "': pot position is not finite");
  sqlite3* db = impl_->db;
  Transaction t(db);
  if (Status s = t.begin(Transaction::Kind::kWrite); !s) return impl_->fail(s.error());
  int64_t id = plant.id;
  if (id == 0) {
    Statement q(db, "SELECT id FROM plants WHERE label = ?");
    q.bind(1, plant.label);
    if (q.next()) id = q.int64(0);
    if (q.failed()) return impl_->fail(q.status("looking up plant").error());
  } else if (Status s = impl_->requirePlant(id); !s) {
    return Error{s.error()};
  }
  if (id == 0) {
    Statement insert(db, "INSERT INTO plants (label, species, pot_x_m, pot_y_m, pot_z_m) VALUES (?, ?, ?, ?, ?)");
    insert.bind(1, plant.label).bind(2, plant.species);
    for (int i = 0; i < 3; ++i) insert.bind(3 + i, plant.pot_position_m[i]);
    if (Status s = insert.run("adding plant '" + plant.label + "'"); !s) return impl_->fail(s.error());
    id = sqlite3_last_insert_rowid(db);
  } else {
    Statement update(db,
                     "UPDATE plants SET label = ?, species = ?, pot_x_m = ?, pot_y_m = ?, pot_z_m = ? WHERE id = ?");
    update.bind(1, plant.label).bind(2, plant.species);
    for (int i = 0; i < 3; ++i) update.bind(3 + i, plant.pot_position_m[i]);
    update.bind(6, id);
    if (Status s = update.run("updating plant " + std::to_string(id)); !s) return impl_->fail(s.error());
  }
  if (Status s = t.commit(); !s) return impl_->fail(s.error());
  return id;
}

Result<int64_t> StudyDb::newLeaf(int64_t plant_id, const std::string& job_id) {
  if (Status s = impl_->requireWritable(); !s) return Error{s.error()};
  Transaction t(impl_->db);
  if (Status s = t.begin(Transaction::Kind::kWrite); !s) return impl_->fail(s.error());
  if (Status s = impl_->requirePlant(plant_id); !s) return Error{s.error()};
  auto job = impl_->jobRowId(job_id);
  if (!job) return Error{job.error()};
  Statement insert(impl_->db,
                   "INSERT INTO leaves (plant_id, first_seen_job, last_seen_job, status) VALUES (?, ?, ?, 'active')");
  insert.bind(1, plant_id).bind(2, *job).bind(3, *job);
  if (Status s = insert.run("adding a leaf"); !s) return impl_->fail(s.error());
  const int64_t id = sqlite3_last_insert_rowid(impl_->db);
  if (Status s = t.commit(); !s) return impl_->fail(s.error());
  return id;
}

Status StudyDb::markLeafSeen(int64_t leaf_id, const std::string& job_id) {
  if (Status s = impl_->requireWritable(); !s) return s;
  Transaction t(impl_->db);
  if (Status s = t.begin(Transaction::Kind::kWrite); !s) return impl_->fail(s.error());
  if (Status s = impl_->markSeen(leaf_id, job_id); !s) return s;
  if (Status s = t.commit(); !s) return impl_->fail(s.error());
  return Status::Ok();
}

Status StudyDb::Impl::markSeen(int64_t leaf_id, const std::string& job_id) {
  auto plant = leafPlant(leaf_id);
  if (!plant) return Error{plant.error()};
  auto job = jobRowId(job_id);
  if (!job) return Error{job.error()};
  Statement update(db, "UPDATE leaves SET last_seen_job = ?, status = 'active' WHERE id = ?");
  update.bind(1, *job).bind(2, leaf_id);
  if (Status s = update.run("marking leaf " + std::to_string(leaf_id) + " seen"); !s) return fail(s.error());
  return Status::Ok();
}

Status StudyDb::markMissing(int64_t leaf_id) {
  if (Status s = impl_->requireWritable(); !s) return s;
  Transaction t(impl_->db);
  if (Status s = t.begin(Transaction::Kind::kWrite); !s) return impl_->fail(s.error());
  if (auto plant = impl_->leafPlant(leaf_id); !plant) return Error{plant.error()};
  Statement update(impl_->db, "UPDATE leaves SET status = 'missing' WHERE id = ?");
  update.bind(1, leaf_id);
  if (Status s = update.run("marking leaf " + std::to_string(leaf_id) + " missing"); !s) return impl_->fail(s.error());
  if (Status s = t.commit(); !s) return impl_->fail(s.error());
  return Status::Ok();
}

Status StudyDb::Impl::requireJson(const std::string& json, const std::string& what) const {
  if (json.empty()) return Status::Ok();
  Statement q(db, "SELECT json_valid(?)");
  q.bind(1, json);
  if (!q.next()) return fail(q.status("checking " + what).error());
  if (q.int64(0) != 1) return fail(what + " is not valid JSON");
  return Status::Ok();
}

Status StudyDb::beginJob(const JobRecord& job) {
  if (Status s = impl_->requireWritable(); !s) return s;
  if (job.job_id.empty()) return impl_->fail("a job needs a job_id");
  if (!isIsoUtc(job.started_utc)) {
    return impl_->fail("job '" + job.job_id + "': started_utc '" + job.started_utc + "' is not ISO-8601 UTC");
  }
  if (!job.ended_utc.empty() && !isIsoUtc(job.ended_utc)) {
    return impl_->fail("job '" + job.job_id + "': ended_utc '" + job.ended_utc + "' is not ISO-8601 UTC");
  }
  if (job.status.empty()) return impl_->fail("job '" + job.job_id + "': empty status");
  if (Status s = impl_->requireJson(job.summary_json, "job '" + job.job_id + "' summary"); !s) return s;
  Transaction t(impl_->db);
  if (Status s = t.begin(Transaction::Kind::kWrite); !s) return impl_->fail(s.error());
  {
    Statement q(impl_->db, "SELECT 1 FROM jobs WHERE job_id = ?");
    q.bind(1, job.job_id);
    if (q.next()) return impl_->fail("job '" + job.job_id + "' is already in the study (job ids are unique)");
  }
  Statement insert(impl_->db,
                   "INSERT INTO jobs (job_id, config_hash, started_utc, ended_utc, status, summary_json) "
                   "VALUES (?, ?, ?, ?, ?, ?)");
  insert.bind(1, job.job_id).bind(2, job.config_hash).bind(3, job.started_utc).bindTextOrNull(4, job.ended_utc);
  insert.bind(5, job.status).bindTextOrNull(6, job.summary_json);
  if (Status s = insert.run("adding job '" + job.job_id + "'"); !s) return impl_->fail(s.error());
  if (Status s = t.commit(); !s) return impl_->fail(s.error());
  return Status::Ok();
}

Status StudyDb::endJob(const std::string& job_id, const std::string& ended_utc, const std::string& status,
                       const std::string& summary_json) {
  if (Status s = impl_->requireWritable(); !s) return s;
  if (!isIsoUtc(ended_utc)) {
    return impl_->fail("job '" + job_id + "': ended_utc '" + ended_utc + "' is not ISO-8601 UTC");
  }
  if (status.empty()) return impl_->fail("job '" + job_id + "': empty status");
  if (Status s = impl_->requireJson(summary_json, "job '" + job_id + "' summary"); !s) return s;
  Transaction t(impl_->db);
  if (Status s = t.begin(Transaction::Kind::kWrite); !s) return impl_->fail(s.error());
  auto job = impl_->jobRowId(job_id);
  if (!job) return Error{job.error()};
  Statement update(impl_->db, "UPDATE jobs SET ended_utc = ?, status = ?, summary_json = ? WHERE id = ?");
  update.bind(1, ended_utc).bind(2, status).bindTextOrNull(3, summary_json).bind(4, *job);
  if (Status s = update.run("ending job '" + job_id + "'"); !s) return impl_->fail(s.error());
  if (Status s = t.commit(); !s) return impl_->fail(s.error());
  return Status::Ok();
}

Status StudyDb::addObservation(const ObservationRecord& o) {
  if (Status s = impl_->requireWritable(); !s) return s;
  const std::string what = "observation of leaf " + std::to_string(o.leaf_id) + " in job '" + o.job_id + "'";
  if (!finite(o.centroid_m) || !finite(o.normal) || !std::isfinite(o.area_m2) || o.area_m2 < 0.0) {
    return impl_->fail(what + ": centroid, normal and area must be finite (area >= 0)");
  }
  std::optional<int32_t> max_index;
  for (const int32_t index : o.point_indices) {
    if (index < 0) return impl_->fail(what + ": point index " + std::to_string(index) + " is negative");
    max_index = std::max(max_index.value_or(index), index);
  }
  Transaction t(impl_->db);
  if (Status s = t.begin(Transaction::Kind::kWrite); !s) return impl_->fail(s.error());
  auto plant = impl_->leafPlant(o.leaf_id);
  if (!plant) return Error{plant.error()};
  if (o.plant_id != 0 && o.plant_id != *plant) {
    return impl_->fail(what + ": the leaf belongs to plant " + std::to_string(*plant) + ", not " +
                       std::to_string(o.plant_id));
  }
  auto job = impl_->jobRowId(o.job_id);
  if (!job) return Error{job.error()};
  if (!o.point_indices.empty()) {
    // Checked against the scan when it is already stored; addPlantScan checks the other order.
    auto count = impl_->scanPointCount(*job, *plant);
    if (!count) return Error{count.error()};
    if (*count && *max_index >= **count) {
      return impl_->fail(what + ": point index " + std::to_string(*max_index) + " is past the job's scan of plant " +
                         std::to_string(*plant) + " (" + std::to_string(**count) + " points)");
    }
  }
  Statement insert(impl_->db,
                   "INSERT INTO observations (job, leaf_id, plant_id, segment_id, centroid_x_m, centroid_y_m, "
                   "centroid_z_m, normal_x, normal_y, normal_z, area_m2, point_indices) "
                   "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  insert.bind(1, *job).bind(2, o.leaf_id).bind(3, *plant).bind(4, o.segment_id);
  for (int i = 0; i < 3; ++i) insert.bind(5 + i, o.centroid_m[i]).bind(8 + i, o.normal[i]);
  insert.bind(11, o.area_m2);
  if (o.point_indices.empty()) {
    insert.bind(12, std::optional<int64_t>());  // not recorded
  } else {
    insert.bindBlob(12, encodeInt32(o.point_indices));
  }
  if (Status s = insert.run("adding the " + what); !s) return impl_->fail(s.error());
  if (Status s = impl_->markSeen(o.leaf_id, o.job_id); !s) return s;
  if (Status s = t.commit(); !s) return impl_->fail(s.error());
  return Status::Ok();
}

Status StudyDb::addPlantScan(const PlantScanRecord& scan) {
  if (Status s = impl_->requireWritable(); !s) return s;
  const std::string what = "scan of plant " + std::to_string(scan.plant_id) + " in job '" + scan.job_id + "'";
  if (scan.points_m.empty()) return impl_->fail(what + ": no points");
  for (size_t i = 0; i < scan.points_m.size(); ++i) {
    if (!scan.points_m[i].allFinite()) return impl_->fail(what + ": point " + std::to_string(i) + " is not finite");
  }
  // Indices are int32 on disk, so a scan must be addressable by them.
  if (scan.points_m.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    return impl_->fail(what + ": " + std::to_string(scan.points_m.size()) + " points is more than int32 indices reach");
  }
  const auto point_count = static_cast<int64_t>(scan.points_m.size());
  sqlite3* db = impl_->db;
  Transaction t(db);
  if (Status s = t.begin(Transaction::Kind::kWrite); !s) return impl_->fail(s.error());
  auto job = impl_->jobRowId(scan.job_id);
  if (!job) return Error{job.error()};
  if (Status s = impl_->requirePlant(scan.plant_id); !s) return s;
  auto existing = impl_->scanPointCount(*job, scan.plant_id);
  if (!existing) return Error{existing.error()};
  if (*existing) {
    return impl_->fail(what + ": the job already stored a scan of this plant (" + std::to_string(**existing) +
                       " points); one scan per plant per job");
  }
  {
    // Observations stored before the scan must still point inside it.
    Statement q(db,
                "SELECT leaf_id, point_indices FROM observations WHERE job = ? AND plant_id = ? AND "
                "point_indices IS NOT NULL");
    q.bind(1, *job).bind(2, scan.plant_id);
    while (q.next()) {
      for (const int32_t index : decodeInt32(q.blob(1))) {
        if (index >= point_count) {
          return impl_->fail(what + ": " + std::to_string(point_count) + " points, but the observation of leaf " +
                             std::to_string(q.int64(0)) + " already names point " + std::to_string(index));
        }
      }
    }
    if (q.failed()) return impl_->fail(q.status("reading the job's observations").error());
  }
  Statement insert(db, "INSERT INTO plant_scans (job, plant_id, point_count, points) VALUES (?, ?, ?, ?)");
  insert.bind(1, *job).bind(2, scan.plant_id).bind(3, point_count).bindBlob(4, encodePoints(scan.points_m));
  if (Status s = insert.run("adding the " + what); !s) return impl_->fail(s.error());
  if (Status s = t.commit(); !s) return impl_->fail(s.error());
  return Status::Ok();
}

Result<std::optional<int64_t>> StudyDb::Impl::scanPointCount(int64_t job_row, int64_t plant_id) const {
  Statement q(db, "SELECT point_count FROM plant_scans WHERE job = ? AND plant_id = ?");
  q.bind(1, job_row).bind(2, plant_id);
  if (q.next()) return std::optional<int64_t>(q.int64(0));
  if (q.failed()) return fail(q.status("looking up the plant's scan").error());
  return std::optional<int64_t>();
}

Result<int64_t> StudyDb::recordAttempt(const AttemptRecord& a, const std::optional<MeasurementRecord>& m) {
  if (Status s = impl_->requireWritable(); !s) return Error{s.error()};
  const std::string what = "attempt on plant " + std::to_string(a.plant_id) + " in job '" + a.job_id + "'";
  if (a.outcome.empty()) return impl_->fail(what + ": empty outcome");
  if (!isIsoUtc(a.time_utc)) return impl_->fail(what + ": time_utc '" + a.time_utc + "' is not ISO-8601 UTC");
  if (m) {
    if (m->instrument.empty()) return impl_->fail(what + ": the measurement names no instrument");
    if (m->x_values.size() != m->y_values.size()) {
      return impl_->fail(what + ": the measurement has " + std::to_string(m->x_values.size()) + " x values and " +
                         std::to_string(m->y_values.size()) + " y values");
    }
    if (!isIsoUtc(m->time_utc)) {
      return impl_->fail(what + ": measurement time_utc '" + m->time_utc + "' is not ISO-8601 UTC");
    }
    std::set<std::string> names;
    for (const auto& [name, value] : m->scalars) {
      if (name.empty() || !names.insert(name).second) {
        return impl_->fail(what + ": measurement scalar names must be non-empty and unique ('" + name + "')");
      }
    }
  }
  sqlite3* db = impl_->db;
  // One transaction: the attempt, its measurement and the measurement's scalars are stored together or not at all.
  Transaction t(db);
  if (Status s = t.begin(Transaction::Kind::kWrite); !s) return impl_->fail(s.error());
  auto job = impl_->jobRowId(a.job_id);
  if (!job) return Error{job.error()};
  if (Status s = impl_->requirePlant(a.plant_id); !s) return Error{s.error()};
  if (a.leaf_id) {
    auto plant = impl_->leafPlant(*a.leaf_id);
    if (!plant) return Error{plant.error()};
    if (*plant != a.plant_id) {
      return impl_->fail(what + ": leaf " + std::to_string(*a.leaf_id) + " belongs to plant " + std::to_string(*plant));
    }
  }
  Statement insert(db,
                   "INSERT INTO attempts (job, plant_id, leaf_id, segment_id, candidate_id, target_x_m, target_y_m, "
                   "target_z_m, normal_x, normal_y, normal_z, outcome, reason, time_utc, position_error_m, "
                   "angle_error_deg) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  insert.bind(1, *job).bind(2, a.plant_id).bind(3, a.leaf_id).bind(4, a.segment_id).bind(5, a.candidate_id);
  for (int i = 0; i < 3; ++i) insert.bind(6 + i, a.target_m[i]).bind(9 + i, a.normal[i]);
  insert.bind(12, a.outcome).bind(13, a.reason).bind(14, a.time_utc);
  insert.bind(15, a.position_error_m).bind(16, a.angle_error_deg);
  if (Status s = insert.run("adding the " + what); !s) return impl_->fail(s.error());
  const int64_t attempt_id = sqlite3_last_insert_rowid(db);
  if (m) {
    Statement measurement(db,
                          "INSERT INTO measurements (attempt_id, instrument, x_unit, y_unit, point_count, x_values, "
                          "y_values, raw_path, time_utc) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
    measurement.bind(1, attempt_id).bind(2, m->instrument).bind(3, m->x_unit).bind(4, m->y_unit);
    measurement.bind(5, static_cast<int64_t>(m->x_values.size()));
    measurement.bindBlob(6, encodeFloat64(m->x_values)).bindBlob(7, encodeFloat64(m->y_values));
    measurement.bind(8, m->raw_path).bind(9, m->time_utc);
    if (Status s = measurement.run("adding the measurement of the " + what); !s) return impl_->fail(s.error());
    const int64_t measurement_id = sqlite3_last_insert_rowid(db);
    for (const auto& [name, value] : m->scalars) {
      Statement scalar(db, "INSERT INTO measurement_scalars (measurement_id, name, value) VALUES (?, ?, ?)");
      scalar.bind(1, measurement_id).bind(2, name).bind(3, value);
      if (Status s = scalar.run("adding scalar '" + name + "' of the " + what); !s) return impl_->fail(s.error());
    }
  }
  if (Status s = t.commit(); !s) return impl_->fail(s.error());
  return attempt_id;
}

// --- queries ---------------------------------------------------------------------------------------------------

Result<std::vector<PlantRecord>> StudyDb::plants() const {
  Statement q(impl_->db, "SELECT id, label, species, pot_x_m, pot_y_m, pot_z_m FROM plants ORDER BY id");
  std::vector<PlantRecord> out;
  while (q.next()) {
    PlantRecord p;
    p.id = q.int64(0);
    p.label = q.text(1);
    p.species = q.text(2);
    p.pot_position_m = {q.real(3), q.real(4), q.real(5)};
    out.push_back(std::move(p));
  }
  if (q.failed()) return impl_->fail(q.status("reading plants").error());
  return out;
}

Result<std::vector<LeafRecord>> StudyDb::leaves(std::optional<int64_t> plant_id) const {
  Statement q(
      impl_->db,
      "SELECT l.id, l.plant_id, f.job_id, s.job_id, l.status FROM leaves l JOIN jobs f ON f.id = "
      "l.first_seen_job JOIN jobs s ON s.id = l.last_seen_job WHERE ?1 IS NULL OR l.plant_id = ?1 ORDER BY l.id");
  q.bind(1, plant_id);
  std::vector<LeafRecord> out;
  while (q.next()) {
    LeafRecord l;
    l.id = q.int64(0);
    l.plant_id = q.int64(1);
    l.first_seen_job = q.text(2);
    l.last_seen_job = q.text(3);
    l.status = leafStatusFrom(q.text(4));
    out.push_back(std::move(l));
  }
  if (q.failed()) return impl_->fail(q.status("reading leaves").error());
  return out;
}

Result<std::vector<JobRecord>> StudyDb::jobs() const {
  Statement q(impl_->db,
              "SELECT job_id, config_hash, started_utc, ended_utc, status, summary_json FROM jobs "
              "ORDER BY julianday(started_utc), id");
  std::vector<JobRecord> out;
  while (q.next()) {
    JobRecord j;
    j.job_id = q.text(0);
    j.config_hash = q.text(1);
    j.started_utc = q.text(2);
    j.ended_utc = q.text(3);
    j.status = q.text(4);
    j.summary_json = q.text(5);
    out.push_back(std::move(j));
  }
  if (q.failed()) return impl_->fail(q.status("reading jobs").error());
  return out;
}

Result<std::vector<StoredAttempt>> StudyDb::Impl::readAttempts(const char* where, int64_t key_a,
                                                               std::optional<int64_t> key_b) const {
  const std::string sql =
      "SELECT a.id, j.job_id, a.plant_id, a.leaf_id, a.segment_id, a.candidate_id, a.target_x_m, a.target_y_m, "
      "a.target_z_m, a.normal_x, a.normal_y, a.normal_z, a.outcome, a.reason, a.time_utc, a.position_error_m, "
      "a.angle_error_deg, m.id, m.instrument, m.x_unit, m.y_unit, m.x_values, m.y_values, m.raw_path, m.time_utc "
      "FROM attempts a JOIN jobs j ON j.id = a.job LEFT JOIN measurements m ON m.attempt_id = a.id WHERE " +
      std::string(where) + " ORDER BY julianday(a.time_utc), a.id";
  Statement q(db, sql.c_str());
  q.bind(1, key_a);
  if (key_b) q.bind(2, *key_b);
  std::vector<StoredAttempt> out;
  while (q.next()) {
    StoredAttempt s;
    s.id = q.int64(0);
    AttemptRecord& a = s.record;
    a.job_id = q.text(1);
    a.plant_id = q.int64(2);
    a.leaf_id = q.optionalInt64(3);
    a.segment_id = static_cast<int>(q.int64(4));
    a.candidate_id = static_cast<int>(q.int64(5));
    a.target_m = {q.real(6), q.real(7), q.real(8)};
    a.normal = {q.real(9), q.real(10), q.real(11)};
    a.outcome = q.text(12);
    a.reason = q.text(13);
    a.time_utc = q.text(14);
    a.position_error_m = q.optionalReal(15);
    a.angle_error_deg = q.optionalReal(16);
    if (!q.isNull(17)) {
      StoredMeasurement m;
      m.id = q.int64(17);
      m.record.instrument = q.text(18);
      m.record.x_unit = q.text(19);
      m.record.y_unit = q.text(20);
      m.record.x_values = decodeFloat64(q.blob(21));
      m.record.y_values = decodeFloat64(q.blob(22));
      m.record.raw_path = q.text(23);
      m.record.time_utc = q.text(24);
      s.measurement = std::move(m);
    }
    out.push_back(std::move(s));
  }
  if (q.failed()) return fail(q.status("reading attempts").error());
  for (StoredAttempt& s : out) {
    if (!s.measurement) continue;
    Statement scalars(db, "SELECT name, value FROM measurement_scalars WHERE measurement_id = ? ORDER BY rowid");
    scalars.bind(1, s.measurement->id);
    while (scalars.next()) s.measurement->record.scalars.emplace_back(scalars.text(0), scalars.real(1));
    if (scalars.failed()) return fail(scalars.status("reading measurement scalars").error());
  }
  return out;
}

Result<std::vector<StoredAttempt>> StudyDb::attempts(const std::string& job_id) const {
  auto job = impl_->jobRowId(job_id);
  if (!job) return Error{job.error()};
  return impl_->readAttempts("a.job = ?1", *job, std::nullopt);
}

std::vector<ObservationRecord> StudyDb::Impl::readObservations(Statement& q) {
  std::vector<ObservationRecord> out;
  while (q.next()) {
    ObservationRecord o;
    o.job_id = q.text(0);
    o.leaf_id = q.int64(1);
    o.plant_id = q.int64(2);
    o.segment_id = static_cast<int>(q.int64(3));
    o.centroid_m = {q.real(4), q.real(5), q.real(6)};
    o.normal = {q.real(7), q.real(8), q.real(9)};
    o.area_m2 = q.real(10);
    o.point_indices = decodeInt32(q.blob(11));  // NULL: empty, not recorded
    out.push_back(std::move(o));
  }
  return out;
}

Result<std::vector<SeriesEntry>> StudyDb::series(int64_t leaf_id) const {
  sqlite3* db = impl_->db;
  Transaction snapshot(db);  // one consistent view even while a job writes
  if (Status s = snapshot.begin(Transaction::Kind::kRead); !s) return impl_->fail(s.error());
  if (auto plant = impl_->leafPlant(leaf_id); !plant) return Error{plant.error()};
  Statement jobs_q(db,
                   "SELECT id, job_id, started_utc FROM jobs WHERE id IN (SELECT job FROM observations WHERE leaf_id "
                   "= ?1 UNION SELECT job FROM attempts WHERE leaf_id = ?1) ORDER BY julianday(started_utc), id");
  jobs_q.bind(1, leaf_id);
  std::vector<std::pair<int64_t, SeriesEntry>> entries;
  while (jobs_q.next()) {
    SeriesEntry e;
    e.job_id = jobs_q.text(1);
    e.job_started_utc = jobs_q.text(2);
    entries.emplace_back(jobs_q.int64(0), std::move(e));
  }
  if (jobs_q.failed()) return impl_->fail(jobs_q.status("reading the leaf's jobs").error());
  std::vector<SeriesEntry> out;
  for (auto& [job, entry] : entries) {
    Statement o(db, (std::string(kObservationColumns) + " WHERE o.job = ? AND o.leaf_id = ?").c_str());
    o.bind(1, job).bind(2, leaf_id);
    auto observations = Impl::readObservations(o);
    if (o.failed()) return impl_->fail(o.status("reading observations").error());
    if (!observations.empty()) entry.observation = observations.front();
    auto attempts = impl_->readAttempts("a.job = ?1 AND a.leaf_id = ?2", job, leaf_id);
    if (!attempts) return Error{attempts.error()};
    entry.attempts = std::move(*attempts);
    out.push_back(std::move(entry));
  }
  return out;
}

Result<std::vector<ObservationRecord>> StudyDb::lastObservations(int64_t plant_id) const {
  if (Status s = impl_->requirePlant(plant_id); !s) return Error{s.error()};
  Statement q(impl_->db, (std::string(kObservationColumns) +
                          " WHERE o.plant_id = ?1 AND o.job = (SELECT j2.id FROM jobs j2 WHERE j2.id IN (SELECT job "
                          "FROM observations WHERE plant_id = ?1) ORDER BY julianday(j2.started_utc) DESC, j2.id DESC "
                          "LIMIT 1) ORDER BY o.leaf_id")
                             .c_str());
  q.bind(1, plant_id);
  auto out = Impl::readObservations(q);
  if (q.failed()) return impl_->fail(q.status("reading the last observations").error());
  return out;
}

Result<std::optional<PlantHistory>> StudyDb::lastPlantScan(int64_t plant_id, const std::string& before_job_id) const {
  sqlite3* db = impl_->db;
  Transaction snapshot(db);  // the scan and its observations from the same commit
  if (Status s = snapshot.begin(Transaction::Kind::kRead); !s) return impl_->fail(s.error());
  if (Status s = impl_->requirePlant(plant_id); !s) return Error{s.error()};
  std::optional<int64_t> before;
  if (!before_job_id.empty()) {
    auto job = impl_->jobRowId(before_job_id);
    if (!job) return Error{job.error()};
    before = *job;
  }
  // Earlier than `before` in the order every listing uses (start time, then row id), so never `before` itself.
  Statement q(db,
              "SELECT j.id, j.job_id, s.point_count, s.points FROM plant_scans s JOIN jobs j ON j.id = s.job "
              "WHERE s.plant_id = ?1 AND (?2 IS NULL OR (julianday(j.started_utc), j.id) < (SELECT "
              "julianday(b.started_utc), b.id FROM jobs b WHERE b.id = ?2)) "
              "ORDER BY julianday(j.started_utc) DESC, j.id DESC LIMIT 1");
  q.bind(1, plant_id).bind(2, before);
  if (!q.next()) {
    if (q.failed()) return impl_->fail(q.status("reading the last scan").error());
    return std::optional<PlantHistory>();
  }
  PlantHistory history;
  const int64_t job = q.int64(0);
  history.scan.job_id = q.text(1);
  history.scan.plant_id = plant_id;
  history.scan.points_m = decodePoints(q.blob(3));
  if (static_cast<int64_t>(history.scan.points_m.size()) != q.int64(2)) {
    return impl_->fail("the scan of plant " + std::to_string(plant_id) + " in job '" + history.scan.job_id +
                       "' holds " + std::to_string(history.scan.points_m.size()) + " points, not its point_count " +
                       std::to_string(q.int64(2)));
  }
  Statement o(db,
              (std::string(kObservationColumns) + " WHERE o.job = ? AND o.plant_id = ? ORDER BY o.leaf_id").c_str());
  o.bind(1, job).bind(2, plant_id);
  history.observations = Impl::readObservations(o);
  if (o.failed()) return impl_->fail(o.status("reading the scan's observations").error());
  return std::optional<PlantHistory>(std::move(history));
}

// --- helpers ---------------------------------------------------------------------------------------------------

std::vector<unsigned char> encodeFloat64(const std::vector<double>& values) {
  constexpr int kBytes = 8;
  std::vector<unsigned char> out(values.size() * kBytes);
  for (size_t i = 0; i < values.size(); ++i) {
    uint64_t bits = 0;
    std::memcpy(&bits, &values[i], sizeof(bits));
    for (int b = 0; b < kBytes; ++b) out[i * kBytes + b] = static_cast<unsigned char>(bits >> (8 * b));  // LE
  }
  return out;
}

std::vector<double> decodeFloat64(const std::vector<unsigned char>& bytes) {
  constexpr int kBytes = 8;
  std::vector<double> out(bytes.size() / kBytes);
  for (size_t i = 0; i < out.size(); ++i) {
    uint64_t bits = 0;
    for (int b = 0; b < kBytes; ++b) bits |= static_cast<uint64_t>(bytes[i * kBytes + b]) << (8 * b);
    std::memcpy(&out[i], &bits, sizeof(bits));
  }
  return out;
}

namespace {

/// Little-endian bytes of 32-bit values (the points' float32 and the indices' int32).
void putLe32(uint32_t bits, unsigned char* out) {
  for (int b = 0; b < 4; ++b) out[b] = static_cast<unsigned char>(bits >> (8 * b));
}
uint32_t getLe32(const unsigned char* in) {
  uint32_t bits = 0;
  for (int b = 0; b < 4; ++b) bits |= static_cast<uint32_t>(in[b]) << (8 * b);
  return bits;
}

}  // namespace

std::vector<unsigned char> encodePoints(const std::vector<Eigen::Vector3f>& points) {
  constexpr int kBytes = 12;
  std::vector<unsigned char> out(points.size() * kBytes);
  for (size_t i = 0; i < points.size(); ++i) {
    for (int axis = 0; axis < 3; ++axis) {
      uint32_t bits = 0;
      std::memcpy(&bits, &points[i][axis], sizeof(bits));
      putLe32(bits, &out[i * kBytes + 4 * axis]);
    }
  }
  return out;
}

std::vector<Eigen::Vector3f> decodePoints(const std::vector<unsigned char>& bytes) {
  constexpr int kBytes = 12;
  std::vector<Eigen::Vector3f> out(bytes.size() / kBytes);
  for (size_t i = 0; i < out.size(); ++i) {
    for (int axis = 0; axis < 3; ++axis) {
      const uint32_t bits = getLe32(&bytes[i * kBytes + 4 * axis]);
      std::memcpy(&out[i][axis], &bits, sizeof(bits));
    }
  }
  return out;
}

std::vector<unsigned char> encodeInt32(const std::vector<int32_t>& values) {
  std::vector<unsigned char> out(values.size() * 4);
  for (size_t i = 0; i < values.size(); ++i) putLe32(static_cast<uint32_t>(values[i]), &out[i * 4]);
  return out;
}

std::vector<int32_t> decodeInt32(const std::vector<unsigned char>& bytes) {
  std::vector<int32_t> out(bytes.size() / 4);
  for (size_t i = 0; i < out.size(); ++i) out[i] = static_cast<int32_t>(getLe32(&bytes[i * 4]));
  return out;
}

const char* toString(LeafStatus status) { return status == LeafStatus::kMissing ? "missing" : "active"; }

}  // namespace leaf_probe::study
