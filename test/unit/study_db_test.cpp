// The study database (leaf_probe/study/study_db.h): round trips of every record, the schema version and its
// migrations, refusals (newer schema, other chamber, not a study, a second writer in this or another process),
// one transaction per attempt, durability under SIGKILL, series ordering, plant scans and the leaves' point indices
// (schema version 2, and a version-1 file migrated to it), the CSV export parsed back, and the `study` tool
// (build/bin/study) with its exit codes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../support/tool_run.h"
#include "leaf_probe/study/migrations.h"
#include "leaf_probe/study/study_db.h"

namespace {

namespace fs = std::filesystem;
using namespace leaf_probe::study;
using leaf_probe::Status;

constexpr char kChamber[] = "chamber-A";

// --- raw SQLite access, to check the file itself rather than through the code under test ---
class RawDb {
 public:
  explicit RawDb(const fs::path& path, bool create = false) {
    sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0), nullptr);
  }
  ~RawDb() { sqlite3_close_v2(db_); }
  RawDb(const RawDb&) = delete;
  RawDb& operator=(const RawDb&) = delete;
  sqlite3* get() { return db_; }
  /// The first column of the first row as text ("" if none).
  std::string scalar(const std::string& sql) {
    sqlite3_stmt* stmt = nullptr;
    std::string out = "<prepare failed: ";
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr) != SQLITE_OK) return out + sqlite3_errmsg(db_) + ">";
    out.clear();
    if (sqlite3_step(stmt) == SQLITE_ROW && sqlite3_column_text(stmt, 0)) {
      out = reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0));
    }
    sqlite3_finalize(stmt);
    return out;
  }
  int64_t count(const std::string& sql) { return std::stoll("0" + scalar(sql)); }
  bool exec(const std::string& sql) { return sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, nullptr) == SQLITE_OK; }

 private:
  sqlite3* db_ = nullptr;
};

/// RFC 4180 rows (quoted fields may hold separators, doubled quotes and line breaks).
std::vector<std::vector<std::string>> readCsv(const fs::path& path) {
  std::ifstream in(path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> row;
  std::string cell;
  bool quoted = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        cell += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cell += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      row.push_back(cell);
      cell.clear();
    } else if (c == '\n') {
      row.push_back(cell);
      rows.push_back(row);
      row.clear();
      cell.clear();
    } else {
      cell += c;
    }
  }
  return rows;
}

/// Rows as column-name -> value maps.
std::vector<std::map<std::string, std::string>> readTable(const fs::path& path) {
  const auto rows = readCsv(path);
  std::vector<std::map<std::string, std::string>> out;
  for (size_t r = 1; r < rows.size(); ++r) {
    std::map<std::string, std::string> m;
    for (size_t c = 0; c < rows[0].size() && c < rows[r].size(); ++c) m[rows[0][c]] = rows[r][c];
    EXPECT_EQ(rows[r].size(), rows[0].size()) << path << " row " << r;
    out.push_back(m);
  }
  return out;
}

using leaf_probe::test::ToolRun;
ToolRun runTool(const std::string& arguments, const fs::path& /*dir*/) {
  return leaf_probe::test::runTool("study", arguments);
}

JobRecord job(const std::string& id, const std::string& started_utc) {
  JobRecord j;
  j.job_id = id;
  j.config_hash = "cfg-" + id;
  j.started_utc = started_utc;
  return j;
}

AttemptRecord attempt(const std::string& job_id, int64_t plant, std::optional<int64_t> leaf, int candidate,
                      const std::string& time_utc) {
  AttemptRecord a;
  a.job_id = job_id;
  a.plant_id = plant;
  a.leaf_id = leaf;
  a.segment_id = 3;
  a.candidate_id = candidate;
  a.target_m = {0.4, -0.1, 0.25};
  a.normal = {0.0, 0.6, 0.8};
  a.outcome = "probed";
  a.time_utc = time_utc;
  return a;
}

MeasurementRecord spectrum(double index, const std::string& time_utc) {
  MeasurementRecord m;
  m.instrument = "raman_sim";
  m.x_unit = "nm";
  m.y_unit = "counts";
  for (int i = 0; i < 5; ++i) {
    m.x_values.push_back(500.0 + 10.0 * i);
    m.y_values.push_back(index * 100.0 + i);
  }
  m.scalars = {{"chlorophyll_index", index}, {"integration_time_ms", 20.0}};
  m.raw_path = "raw/spectrum.txt";
  m.time_utc = time_utc;
  return m;
}

/// `n` points that need every float32 bit to read back: thirds, a subnormal, the extremes, a negative zero.
std::vector<Eigen::Vector3f> scanPoints(int n, float offset) {
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < n; ++i) points.emplace_back(offset + i / 3.0f, -0.1f * i, 0.25f + 1e-7f * i);
  if (n >= 3) {
    points[0] = {std::numeric_limits<float>::denorm_min(), -0.0f, std::numeric_limits<float>::max()};
    points[1] = {std::numeric_limits<float>::lowest(), std::numeric_limits<float>::min(), 1.0f / 3.0f};
  }
  return points;
}

/// Bit for bit (a -0.0f must stay -0.0f), which == on floats does not check.
bool sameBits(const std::vector<Eigen::Vector3f>& a, const std::vector<Eigen::Vector3f>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(a[i].data(), b[i].data(), 3 * sizeof(float)) != 0) return false;
  }
  return true;
}

ObservationRecord observation(const std::string& job_id, int64_t leaf, int segment, std::vector<int32_t> indices) {
  ObservationRecord o;
  o.job_id = job_id;
  o.leaf_id = leaf;
  o.segment_id = segment;
  o.centroid_m = {0.5, 0.1, 0.2};
  o.area_m2 = 0.001;
  o.point_indices = std::move(indices);
  return o;
}

class StudyDbTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("study_db_test_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "study.db").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// A study with one plant, one job, one leaf; returns it open for writing.
  StudyDb makeStudy(int64_t* plant = nullptr, int64_t* leaf = nullptr) {
    auto db = StudyDb::create(path_, kChamber);
    EXPECT_TRUE(db.ok()) << (db.ok() ? "" : db.error());
    PlantRecord p;
    p.label = "pot-1";
    p.species = "Arabidopsis thaliana";
    p.pot_position_m = {0.5, 0.1, 0.0};
    const int64_t plant_id = *db->upsertPlant(p);
    EXPECT_TRUE(db->beginJob(job("day-1", "2024-05-01T08:00:00Z")).ok());
    const int64_t leaf_id = *db->newLeaf(plant_id, "day-1");
    if (plant) *plant = plant_id;
    if (leaf) *leaf = leaf_id;
    return std::move(*db);
  }

  fs::path dir_;
  std::string path_;
};

// --- file, schema, identity -------------------------------------------------------------------------------------

TEST_F(StudyDbTest, CreateThenOpenRoundTripsEveryRecord) {
  int64_t plant = 0, leaf = 0;
  {
    StudyDb db = makeStudy(&plant, &leaf);
    EXPECT_EQ(db.schemaVersion(), kSchemaVersion);
    ObservationRecord o;
    o.job_id = "day-1";
    o.leaf_id = leaf;
    o.segment_id = 4;
    o.centroid_m = {0.51, 0.12, 0.2};
    o.normal = {0.0, 0.0, 1.0};
    o.area_m2 = 0.0012;
    ASSERT_TRUE(db.addObservation(o).ok());
    AttemptRecord a = attempt("day-1", plant, leaf, 2, "2024-05-01T08:10:00.250Z");
    a.position_error_m = 0.0015;
    a.angle_error_deg = 2.5;
    auto id = db.recordAttempt(a, spectrum(0.7, "2024-05-01T08:10:01Z"));
    ASSERT_TRUE(id.ok()) << id.error();
    ASSERT_TRUE(db.endJob("day-1", "2024-05-01T09:00:00Z", "done", R"({"probed": 1})").ok());
  }
  auto db = StudyDb::open(path_, kChamber, Mode::kRead);
  ASSERT_TRUE(db.ok()) << db.error();
  EXPECT_EQ(db->chamber(), kChamber);
  const auto plants = *db->plants();
  ASSERT_EQ(plants.size(), 1u);
  EXPECT_EQ(plants[0].label, "pot-1");
  EXPECT_EQ(plants[0].species, "Arabidopsis thaliana");
  EXPECT_EQ(plants[0].pot_position_m, Eigen::Vector3d(0.5, 0.1, 0.0));
  const auto jobs = *db->jobs();
  ASSERT_EQ(jobs.size(), 1u);
  EXPECT_EQ(jobs[0].job_id, "day-1");
  EXPECT_EQ(jobs[0].config_hash, "cfg-day-1");
  EXPECT_EQ(jobs[0].ended_utc, "2024-05-01T09:00:00Z");
  EXPECT_EQ(jobs[0].status, "done");
  EXPECT_EQ(jobs[0].summary_json, R"({"probed": 1})");
  const auto leaves = *db->leaves();
  ASSERT_EQ(leaves.size(), 1u);
  EXPECT_EQ(leaves[0].plant_id, plant);
  EXPECT_EQ(leaves[0].first_seen_job, "day-1");
  EXPECT_EQ(leaves[0].status, LeafStatus::kActive);
  const auto attempts = *db->attempts("day-1");
  ASSERT_EQ(attempts.size(), 1u);
  const AttemptRecord& a = attempts[0].record;
  EXPECT_EQ(a.leaf_id, leaf);
  EXPECT_EQ(a.candidate_id, 2);
  EXPECT_EQ(a.target_m, Eigen::Vector3d(0.4, -0.1, 0.25));
  EXPECT_EQ(a.position_error_m, 0.0015);
  EXPECT_EQ(a.angle_error_deg, 2.5);
  ASSERT_TRUE(attempts[0].measurement.has_value());
  const MeasurementRecord& m = attempts[0].measurement->record;
  EXPECT_EQ(m.x_values, spectrum(0.7, "").x_values);
  EXPECT_EQ(m.y_values, spectrum(0.7, "").y_values);
  ASSERT_EQ(m.scalars.size(), 2u);
  EXPECT_EQ(m.scalars[0].first, "chlorophyll_index");
  EXPECT_EQ(m.scalars[0].second, 0.7);
  EXPECT_EQ(m.x_unit, "nm");
  EXPECT_EQ(m.raw_path, "raw/spectrum.txt");
  const auto observations = *db->lastObservations(plant);
  ASSERT_EQ(observations.size(), 1u);
  EXPECT_EQ(observations[0].segment_id, 4);
  EXPECT_EQ(observations[0].area_m2, 0.0012);
  EXPECT_EQ(observations[0].centroid_m, Eigen::Vector3d(0.51, 0.12, 0.2));
}

TEST_F(StudyDbTest, FileRecordsSchemaVersionWalAndApplicationId) {
  { makeStudy(); }
  RawDb raw(path_);
  EXPECT_EQ(raw.scalar("PRAGMA user_version"), std::to_string(kSchemaVersion));
  EXPECT_EQ(raw.scalar("PRAGMA application_id"), std::to_string(kApplicationId));
  EXPECT_EQ(raw.scalar("PRAGMA journal_mode"), "wal");
  EXPECT_EQ(raw.scalar("SELECT chamber FROM study"), kChamber);
  EXPECT_EQ(raw.scalar("PRAGMA integrity_check"), "ok");
}

TEST_F(StudyDbTest, CreateRefusesAnExistingFileAndAnEmptyChamber) {
  { makeStudy(); }
  auto again = StudyDb::create(path_, kChamber);
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().find("already exists"), std::string::npos) << again.error();
  auto unnamed = StudyDb::create((dir_ / "other.db").string(), "");
  ASSERT_FALSE(unnamed.ok());
  EXPECT_FALSE(fs::exists(dir_ / "other.db"));
}

TEST_F(StudyDbTest, NewerSchemaIsRefusedNamingBothVersions) {
  { makeStudy(); }
  {
    RawDb raw(path_);
    ASSERT_TRUE(raw.exec("PRAGMA user_version = 7"));
  }
  for (Mode mode : {Mode::kRead, Mode::kWrite}) {
    auto db = StudyDb::open(path_, kChamber, mode);
    ASSERT_FALSE(db.ok());
    EXPECT_NE(db.error().find("schema version 7"), std::string::npos) << db.error();
    EXPECT_NE(db.error().find("leaf_probe's " + std::to_string(kSchemaVersion)), std::string::npos) << db.error();
    EXPECT_NE(db.error().find(path_), std::string::npos) << db.error();
  }
  RawDb raw(path_);
  EXPECT_EQ(raw.scalar("PRAGMA user_version"), "7");  // refused without touching it
}

TEST_F(StudyDbTest, OtherChamberIsRefusedNamingBoth) {
  { makeStudy(); }
  auto db = StudyDb::open(path_, "chamber-B", Mode::kWrite);
  ASSERT_FALSE(db.ok());
  EXPECT_NE(db.error().find("'chamber-A'"), std::string::npos) << db.error();
  EXPECT_NE(db.error().find("'chamber-B'"), std::string::npos) << db.error();
  auto any = StudyDb::open(path_, "", Mode::kRead);
  ASSERT_TRUE(any.ok()) << any.error();
  EXPECT_EQ(any->chamber(), kChamber);
}

TEST_F(StudyDbTest, MissingFileTextFileAndForeignSqliteFileAreNotStudies) {
  auto missing = StudyDb::open((dir_ / "nope.db").string(), "", Mode::kRead);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("no such study file"), std::string::npos) << missing.error();
  EXPECT_FALSE(fs::exists(dir_ / "nope.db"));

  const fs::path text = dir_ / "notes.txt";
  std::ofstream(text) << "plant,leaf\n1,2\n";
  auto not_sqlite = StudyDb::open(text.string(), "", Mode::kRead);
  ASSERT_FALSE(not_sqlite.ok());
  EXPECT_NE(not_sqlite.error().find("not a study"), std::string::npos) << not_sqlite.error();

  const fs::path other = dir_ / "other.sqlite";
  {
    sqlite3* db = nullptr;
    sqlite3_open(other.c_str(), &db);
    sqlite3_exec(db, "CREATE TABLE t (x); INSERT INTO t VALUES (1)", nullptr, nullptr, nullptr);
    sqlite3_close(db);
  }
  auto foreign = StudyDb::open(other.string(), "", Mode::kWrite);
  ASSERT_FALSE(foreign.ok());
  EXPECT_NE(foreign.error().find("not a leaf_probe study"), std::string::npos) << foreign.error();
  RawDb raw(other);
  EXPECT_EQ(raw.scalar("PRAGMA user_version"), "0");  // not migrated into a study
}

// --- one writer -------------------------------------------------------------------------------------------------

TEST_F(StudyDbTest, SecondWriterInAnotherProcessIsRefusedNamingTheFileAndHolder) {
  StudyDb writer = makeStudy();
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(pipe_fds[0]);
    // Exit codes: 0 refused as expected; 1 wrongly admitted; 2 wrong message; 3 a reader could not read.
    auto second = StudyDb::open(path_, kChamber, Mode::kWrite);
    std::string message = second.ok() ? std::string() : second.error();
    if (::write(pipe_fds[1], message.data(), message.size()) < 0) ::_exit(4);
    if (second.ok()) ::_exit(1);
    if (message.find(path_) == std::string::npos ||
        message.find("pid " + std::to_string(::getppid())) == std::string::npos) {
      ::_exit(2);
    }
    auto reader = StudyDb::open(path_, kChamber, Mode::kRead);
    if (!reader.ok() || reader->plants()->size() != 1) ::_exit(3);
    ::_exit(0);
  }
  ::close(pipe_fds[1]);
  std::string message;
  std::array<char, 512> buffer{};
  ssize_t n = 0;
  while ((n = ::read(pipe_fds[0], buffer.data(), buffer.size())) > 0) message.append(buffer.data(), n);
  ::close(pipe_fds[0]);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "child saw: " << message;
  EXPECT_NE(message.find("open for writing by another process"), std::string::npos) << message;

  // Once the first writer closes, a writer in another process is admitted.
  { StudyDb closed = std::move(writer); }
  const pid_t next = ::fork();
  ASSERT_GE(next, 0);
  if (next == 0) ::_exit(StudyDb::open(path_, kChamber, Mode::kWrite).ok() ? 0 : 1);
  ::waitpid(next, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST_F(StudyDbTest, SecondWriterInTheSameProcessIsRefusedAndReadersAreNot) {
  StudyDb writer = makeStudy();
  auto second = StudyDb::open(path_, "", Mode::kWrite);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.error().find(path_), std::string::npos);
  auto reader = StudyDb::open(path_, "", Mode::kRead);
  ASSERT_TRUE(reader.ok()) << reader.error();
  EXPECT_EQ(reader->jobs()->size(), 1u);
  // A reader sees each committed write at once (WAL), and may not write.
  ASSERT_TRUE(writer.beginJob(job("day-2", "2024-05-02T08:00:00Z")).ok());
  EXPECT_EQ(reader->jobs()->size(), 2u);
  Status refused = reader->beginJob(job("day-3", "2024-05-03T08:00:00Z"));
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("reading only"), std::string::npos) << refused.error();
}

// --- migrations -------------------------------------------------------------------------------------------------

TEST_F(StudyDbTest, MigrationsApplyStepsInOrderFromVersionZeroAllOrNothing) {
  RawDb raw(dir_ / "m.db", true);
  const std::vector<MigrationStep> two = {{1, "CREATE TABLE t (a INTEGER)"},
                                          {2, "ALTER TABLE t ADD COLUMN b TEXT DEFAULT 'x'"}};
  auto version = applyMigrations(raw.get(), two);
  ASSERT_TRUE(version.ok()) << version.error();
  EXPECT_EQ(*version, 2);
  EXPECT_EQ(raw.scalar("PRAGMA user_version"), "2");
  ASSERT_TRUE(raw.exec("INSERT INTO t (a) VALUES (5)"));
  EXPECT_EQ(raw.scalar("SELECT b FROM t WHERE a = 5"), "x");  // step 2 ran after step 1

  // Applying the same list again changes nothing; a failing step 4 undoes step 3 with it.
  EXPECT_EQ(*applyMigrations(raw.get(), two), 2);
  auto failing = two;
  failing.push_back({3, "CREATE TABLE u (x)"});
  failing.push_back({4, "INSERT INTO no_such_table VALUES (1)"});
  auto failed = applyMigrations(raw.get(), failing);
  ASSERT_FALSE(failed.ok());
  EXPECT_NE(failed.error().find("version 4"), std::string::npos) << failed.error();
  EXPECT_EQ(raw.scalar("PRAGMA user_version"), "2");
  EXPECT_EQ(raw.count("SELECT count(*) FROM sqlite_master WHERE name = 'u'"), 0);

  // A file newer than the list is refused naming both; a list out of order is refused.
  auto older_list = applyMigrations(raw.get(), {{1, "CREATE TABLE v (x)"}});
  ASSERT_FALSE(older_list.ok());
  EXPECT_NE(older_list.error().find("schema version 2 is newer than this leaf_probe's 1"), std::string::npos)
      << older_list.error();
  EXPECT_FALSE(applyMigrations(raw.get(), {{3, "SELECT 1"}, {3, "SELECT 1"}}).ok());
}

TEST_F(StudyDbTest, ShippedMigrationsEndAtTheSchemaVersionAndCreateEveryTable) {
  const auto steps = schemaMigrations();
  ASSERT_FALSE(steps.empty());
  EXPECT_EQ(steps.front().to_version, 1);  // migrations from the first version on
  EXPECT_EQ(steps.back().to_version, kSchemaVersion);
  RawDb raw(dir_ / "fresh.db", true);
  ASSERT_EQ(*applyMigrations(raw.get(), steps), kSchemaVersion);
  for (const char* table : {"study", "plants", "jobs", "leaves", "observations", "attempts", "measurements",
                            "measurement_scalars", "plant_scans"}) {
    EXPECT_EQ(
        raw.count(std::string("SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = '") + table + "'"), 1)
        << table;
  }
  EXPECT_EQ(raw.count("SELECT count(*) FROM pragma_table_info('observations') WHERE name = 'point_indices'"), 1);
}

TEST_F(StudyDbTest, VersionOneStudyMigratesToTwoKeepingEveryRowAndThenTakesScans) {
  {
    // A study as a version-1 leaf_probe made it: only the first step, then rows written as that version did.
    RawDb raw(path_, true);
    ASSERT_EQ(*applyMigrations(raw.get(), {schemaMigrations().front()}), 1);
    ASSERT_TRUE(raw.exec("PRAGMA journal_mode = WAL"));
    ASSERT_TRUE(raw.exec("PRAGMA application_id = " + std::to_string(kApplicationId)));
    ASSERT_TRUE(raw.exec(std::string("INSERT INTO study VALUES (1, '") + kChamber + "', '2024-04-30T12:00:00Z')"));
    ASSERT_TRUE(raw.exec("INSERT INTO plants VALUES (1, 'pot-1', 'basil', 0.5, 0.1, 0.0)"));
    ASSERT_TRUE(
        raw.exec("INSERT INTO jobs VALUES (1, 'day-1', 'abc', '2024-05-01T08:00:00Z', "
                 "'2024-05-01T09:00:00Z', 'done', '{\"probed\": 1}')"));
    ASSERT_TRUE(raw.exec("INSERT INTO leaves VALUES (1, 1, 1, 1, 'active')"));
    ASSERT_TRUE(raw.exec("INSERT INTO observations VALUES (1, 1, 1, 1, 4, 0.51, 0.12, 0.2, 0, 0, 1, 0.0012)"));
    ASSERT_TRUE(
        raw.exec("INSERT INTO attempts (id, job, plant_id, leaf_id, segment_id, candidate_id, outcome, "
                 "reason, time_utc) VALUES (1, 1, 1, 1, 4, 0, 'probed', '', '2024-05-01T08:10:00Z')"));
    ASSERT_TRUE(
        raw.exec("INSERT INTO measurements (id, attempt_id, instrument, point_count, x_values, y_values, "
                 "time_utc) VALUES (1, 1, 'raman_sim', 0, x'', x'', '2024-05-01T08:10:01Z')"));
    ASSERT_TRUE(raw.exec("INSERT INTO measurement_scalars VALUES (1, 'chlorophyll_index', 0.7)"));
    EXPECT_EQ(raw.scalar("PRAGMA user_version"), "1");
  }
  // Read-only it stays as it is (refused, naming both versions); the first writer migrates it.
  auto reader = StudyDb::open(path_, kChamber, Mode::kRead);
  ASSERT_FALSE(reader.ok());
  EXPECT_NE(reader.error().find("schema version 1 is older than this leaf_probe's 2"), std::string::npos)
      << reader.error();
  {
    auto db = StudyDb::open(path_, kChamber, Mode::kWrite);
    ASSERT_TRUE(db.ok()) << db.error();
    EXPECT_EQ(db->schemaVersion(), 2);
    RawDb raw(path_);
    EXPECT_EQ(raw.scalar("PRAGMA user_version"), "2");
    EXPECT_EQ(raw.scalar("PRAGMA integrity_check"), "ok");
    EXPECT_EQ(raw.scalar("PRAGMA foreign_key_check"), "");

    // Every version-1 row is there, through the API.
    ASSERT_EQ(db->plants()->size(), 1u);
    EXPECT_EQ(db->plants()->front().species, "basil");
    ASSERT_EQ(db->jobs()->size(), 1u);
    EXPECT_EQ(db->jobs()->front().summary_json, R"({"probed": 1})");
    ASSERT_EQ(db->leaves()->size(), 1u);
    const auto series = *db->series(1);
    ASSERT_EQ(series.size(), 1u);
    ASSERT_TRUE(series[0].observation.has_value());
    EXPECT_EQ(series[0].observation->segment_id, 4);
    EXPECT_EQ(series[0].observation->area_m2, 0.0012);
    EXPECT_TRUE(series[0].observation->point_indices.empty());  // NULL: not recorded in version 1
    ASSERT_EQ(series[0].attempts.size(), 1u);
    ASSERT_TRUE(series[0].attempts[0].measurement.has_value());
    EXPECT_EQ(series[0].attempts[0].measurement->record.scalars.at(0).second, 0.7);
    EXPECT_FALSE(db->lastPlantScan(1)->has_value());  // version 1 stored no scans

    // And it takes version-2 writes.
    ASSERT_TRUE(db->beginJob(job("day-2", "2024-05-02T08:00:00Z")).ok());
    ASSERT_TRUE(db->addPlantScan({"day-2", 1, scanPoints(5, 0.5f)}).ok());
    ASSERT_TRUE(db->addObservation(observation("day-2", 1, 2, {0, 3, 4})).ok());
    const auto last = *db->lastPlantScan(1);
    ASSERT_TRUE(last.has_value());
    EXPECT_EQ(last->scan.job_id, "day-2");
    EXPECT_TRUE(sameBits(last->scan.points_m, scanPoints(5, 0.5f)));
    ASSERT_EQ(last->observations.size(), 1u);
    EXPECT_EQ(last->observations[0].point_indices, (std::vector<int32_t>{0, 3, 4}));
    EXPECT_FALSE(db->lastPlantScan(1, "day-2")->has_value());  // day-1, before it, has none
  }
  auto migrated = StudyDb::open(path_, kChamber, Mode::kRead);
  ASSERT_TRUE(migrated.ok()) << migrated.error();
  EXPECT_EQ(migrated->schemaVersion(), 2);
  RawDb raw(path_);
  EXPECT_EQ(raw.count("SELECT count(*) FROM attempts"), 1);
  EXPECT_EQ(raw.count("SELECT count(*) FROM observations"), 2);
  EXPECT_EQ(raw.count("SELECT count(*) FROM plant_scans"), 1);
}

TEST_F(StudyDbTest, SchemaVersionThreeIsRefusedNamingBothVersions) {
  { makeStudy(); }
  {
    RawDb raw(path_);
    ASSERT_TRUE(raw.exec("PRAGMA user_version = 3"));
  }
  for (Mode mode : {Mode::kRead, Mode::kWrite}) {
    auto db = StudyDb::open(path_, kChamber, mode);
    ASSERT_FALSE(db.ok());
    EXPECT_NE(db.error().find("schema version 3 is newer than this leaf_probe's 2"), std::string::npos) << db.error();
  }
  RawDb raw(path_);
  EXPECT_EQ(raw.scalar("PRAGMA user_version"), "3");
}

// --- writing rules ----------------------------------------------------------------------------------------------

TEST_F(StudyDbTest, AttemptAndMeasurementAreOneTransaction) {
  int64_t plant = 0, leaf = 0;
  { makeStudy(&plant, &leaf); }
  {
    // A fault injected after the attempt and measurement rows are written, at the last scalar.
    RawDb raw(path_);
    ASSERT_TRUE(
        raw.exec("CREATE TRIGGER fail_boom BEFORE INSERT ON measurement_scalars WHEN NEW.name = 'boom' "
                 "BEGIN SELECT RAISE(ABORT, 'injected fault'); END"));
  }
  auto db = StudyDb::open(path_, kChamber, Mode::kWrite);
  ASSERT_TRUE(db.ok()) << db.error();
  MeasurementRecord m = spectrum(0.5, "2024-05-01T08:01:00Z");
  m.scalars.emplace_back("boom", 1.0);
  auto failed = db->recordAttempt(attempt("day-1", plant, leaf, 0, "2024-05-01T08:01:00Z"), m);
  ASSERT_FALSE(failed.ok());
  EXPECT_NE(failed.error().find("injected fault"), std::string::npos) << failed.error();
  // The next attempt commits on its own.
  ASSERT_TRUE(
      db->recordAttempt(attempt("day-1", plant, leaf, 1, "2024-05-01T08:02:00Z"), spectrum(0.6, "2024-05-01T08:02:00Z"))
          .ok());
  RawDb raw(path_);
  EXPECT_EQ(raw.count("SELECT count(*) FROM attempts"), 1);
  EXPECT_EQ(raw.count("SELECT count(*) FROM measurements"), 1);
  EXPECT_EQ(raw.count("SELECT count(*) FROM measurement_scalars"), 2);
  EXPECT_EQ(raw.count("SELECT candidate_id FROM attempts"), 1);
}

TEST_F(StudyDbTest, InvalidRecordsAreRefusedAndStoreNothing) {
  int64_t plant = 0, leaf = 0;
  StudyDb db = makeStudy(&plant, &leaf);
  MeasurementRecord uneven = spectrum(0.5, "2024-05-01T08:01:00Z");
  uneven.y_values.pop_back();
  auto r = db.recordAttempt(attempt("day-1", plant, leaf, 0, "2024-05-01T08:01:00Z"), uneven);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("5 x values and 4 y values"), std::string::npos) << r.error();
  EXPECT_FALSE(db.recordAttempt(attempt("day-1", plant, leaf, 0, "08:01 yesterday")).ok());
  EXPECT_FALSE(db.recordAttempt(attempt("day-9", plant, leaf, 0, "2024-05-01T08:01:00Z")).ok());
  MeasurementRecord twice = spectrum(0.5, "2024-05-01T08:01:00Z");
  twice.scalars.emplace_back("chlorophyll_index", 2.0);
  EXPECT_FALSE(db.recordAttempt(attempt("day-1", plant, leaf, 0, "2024-05-01T08:01:00Z"), twice).ok());
  PlantRecord other;
  other.label = "pot-2";
  const int64_t plant2 = *db.upsertPlant(other);
  auto wrong_plant = db.recordAttempt(attempt("day-1", plant2, leaf, 0, "2024-05-01T08:01:00Z"));
  ASSERT_FALSE(wrong_plant.ok());
  EXPECT_NE(wrong_plant.error().find("belongs to plant"), std::string::npos) << wrong_plant.error();
  EXPECT_TRUE(db.attempts("day-1")->empty());

  Status duplicate_job = db.beginJob(job("day-1", "2024-05-09T08:00:00Z"));
  ASSERT_FALSE(duplicate_job.ok());
  EXPECT_NE(duplicate_job.error().find("unique"), std::string::npos) << duplicate_job.error();
  EXPECT_FALSE(db.endJob("day-1", "2024-05-01T09:00:00Z", "done", "{not json").ok());
  EXPECT_FALSE(db.beginJob(job("day-2", "2024-05-02 08:00")).ok());
  ObservationRecord o;
  o.job_id = "day-1";
  o.leaf_id = leaf;
  o.area_m2 = std::nan("");
  EXPECT_FALSE(db.addObservation(o).ok());
  EXPECT_TRUE(db.lastObservations(plant)->empty());
}

TEST_F(StudyDbTest, PlantsUpsertByLabelAndLeavesKeepTheirIdWhenMissing) {
  int64_t plant = 0, leaf = 0;
  StudyDb db = makeStudy(&plant, &leaf);
  PlantRecord moved;
  moved.label = "pot-1";
  moved.species = "Arabidopsis thaliana";
  moved.pot_position_m = {0.51, 0.09, 0.0};  // the pot was moved by a centimetre
  EXPECT_EQ(*db.upsertPlant(moved), plant);
  ASSERT_EQ(db.plants()->size(), 1u);
  EXPECT_EQ(db.plants()->front().pot_position_m, moved.pot_position_m);

  ASSERT_TRUE(db.beginJob(job("day-2", "2024-05-02T08:00:00Z")).ok());
  ASSERT_TRUE(db.markMissing(leaf).ok());
  EXPECT_EQ(db.leaves(plant)->front().status, LeafStatus::kMissing);
  ASSERT_TRUE(db.markLeafSeen(leaf, "day-2").ok());
  const LeafRecord seen = db.leaves(plant)->front();
  EXPECT_EQ(seen.id, leaf);
  EXPECT_EQ(seen.status, LeafStatus::kActive);
  EXPECT_EQ(seen.first_seen_job, "day-1");
  EXPECT_EQ(seen.last_seen_job, "day-2");
  EXPECT_TRUE(db.leaves(plant + 1)->empty());
  EXPECT_FALSE(db.markMissing(leaf + 100).ok());
}

// --- durability -------------------------------------------------------------------------------------------------

/// The child's loop: one attempt with a measurement per transaction, each commit reported through `report_fd`.
[[noreturn]] void writeAttemptsUntilKilled(const std::string& path, int64_t plant, int64_t leaf, int report_fd) {
  constexpr int kMaxAttempts = 1000000;  // a bound, in case the parent never kills it
  auto db = StudyDb::open(path, kChamber, Mode::kWrite);
  if (!db.ok()) ::_exit(3);
  for (int64_t n = 1; n <= kMaxAttempts; ++n) {
    const std::string now = utcNow();
    AttemptRecord a = attempt("day-1", plant, leaf, static_cast<int>(n), now);
    MeasurementRecord m = spectrum(static_cast<double>(n), now);
    m.x_values.resize(64, 900.0);  // a bigger measurement, so that kills land inside writes too
    m.y_values.resize(64, static_cast<double>(n));
    if (!db->recordAttempt(a, m).ok()) ::_exit(4);
    if (::write(report_fd, &n, sizeof(n)) != sizeof(n)) ::_exit(5);
  }
  ::_exit(0);
}

TEST_F(StudyDbTest, SigkillAtAnyMomentLeavesEveryCommittedAttemptWholeAndNoHalfOne) {
  int64_t plant = 0, leaf = 0;
  { makeStudy(&plant, &leaf); }
  constexpr int kRounds = 12;
  constexpr int kMaxKillDelayUs = 60000;
  int64_t committed_before = 0;
  for (int round = 0; round < kRounds; ++round) {
    std::mt19937 rng(static_cast<unsigned>(round + 1));  // fixed seeds: the same kill moments on every run
    const int delay_us = std::uniform_int_distribution<int>(0, kMaxKillDelayUs)(rng);
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ::close(fds[0]);
      writeAttemptsUntilKilled(path_, plant, leaf, fds[1]);
    }
    ::close(fds[1]);
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us));
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "round " << round << ": the child exited by itself with "
                                     << WEXITSTATUS(status);
    int64_t reported = 0, n = 0;
    while (::read(fds[0], &n, sizeof(n)) == sizeof(n)) reported = n;
    ::close(fds[0]);

    {
      // A reader first: it must see the committed attempts of a writer that was killed (WAL recovery).
      auto reader = StudyDb::open(path_, kChamber, Mode::kRead);
      ASSERT_TRUE(reader.ok()) << reader.error();
      EXPECT_GE(static_cast<int64_t>(reader->attempts("day-1")->size()) - committed_before, reported);
    }
    RawDb raw(path_);
    ASSERT_EQ(raw.scalar("PRAGMA integrity_check"), "ok") << "round " << round;
    ASSERT_EQ(raw.scalar("PRAGMA foreign_key_check"), "") << "round " << round;
    const int64_t total = raw.count("SELECT count(*) FROM attempts");
    // Every reported commit is there; at most one more (committed, killed before it was reported).
    EXPECT_GE(total - committed_before, reported) << "round " << round << " delay " << delay_us << " us";
    EXPECT_LE(total - committed_before, reported + 1) << "round " << round;
    EXPECT_EQ(raw.count("SELECT count(*) FROM attempts a LEFT JOIN measurements m ON m.attempt_id = a.id "
                        "WHERE m.id IS NULL"),
              0)
        << "an attempt without its measurement, round " << round;
    EXPECT_EQ(raw.count("SELECT count(*) FROM measurements WHERE point_count <> 64 OR length(y_values) <> 512"), 0);
    EXPECT_EQ(raw.count("SELECT count(*) FROM measurement_scalars"), 2 * total);
    // The stored chlorophyll index is the one written with that attempt (its candidate number).
    EXPECT_EQ(raw.count("SELECT count(*) FROM attempts a JOIN measurements m ON m.attempt_id = a.id JOIN "
                        "measurement_scalars s ON s.measurement_id = m.id AND s.name = 'chlorophyll_index' "
                        "WHERE s.value <> a.candidate_id"),
              0);
    std::cout << "round " << round << ": killed after " << delay_us << " us, " << reported << " attempts reported, "
              << total - committed_before << " stored\n";
    committed_before = total;
    // The kill released the writer lock.
    EXPECT_TRUE(StudyDb::open(path_, kChamber, Mode::kWrite).ok()) << "round " << round;
  }
  EXPECT_GT(committed_before, 0) << "no round committed anything: the test proved nothing";
}

// --- queries ----------------------------------------------------------------------------------------------------

TEST_F(StudyDbTest, SeriesIsOrderedByJobStartWithObservationsAttemptsAndScalars) {
  int64_t plant = 0, leaf = 0;
  StudyDb db = makeStudy(&plant, &leaf);  // day-1 started 2024-05-01T08:00:00Z
  // Begun out of order; the half-second one starts after day-1 although its text sorts before it.
  ASSERT_TRUE(db.beginJob(job("day-3", "2024-05-03T08:00:00Z")).ok());
  ASSERT_TRUE(db.beginJob(job("day-1b", "2024-05-01T08:00:00.500Z")).ok());
  ASSERT_TRUE(db.beginJob(job("day-2", "2024-05-02T08:00:00Z")).ok());
  ASSERT_TRUE(db.beginJob(job("day-4", "2024-05-04T08:00:00Z")).ok());  // leaf neither seen nor probed
  const std::vector<std::pair<std::string, double>> seen = {
      {"day-3", 0.0030}, {"day-1", 0.0010}, {"day-2", 0.0020}, {"day-1b", 0.0011}};
  for (const auto& [job_id, area] : seen) {
    ObservationRecord o;
    o.job_id = job_id;
    o.leaf_id = leaf;
    o.area_m2 = area;
    ASSERT_TRUE(db.addObservation(o).ok());
  }
  // day-2: two attempts, recorded in reverse time order; day-3: one failed attempt without a measurement.
  ASSERT_TRUE(
      db.recordAttempt(attempt("day-2", plant, leaf, 1, "2024-05-02T08:20:00Z"), spectrum(0.62, "2024-05-02T08:20:00Z"))
          .ok());
  ASSERT_TRUE(
      db.recordAttempt(attempt("day-2", plant, leaf, 0, "2024-05-02T08:10:00Z"), spectrum(0.61, "2024-05-02T08:10:00Z"))
          .ok());
  AttemptRecord failed = attempt("day-3", plant, leaf, 0, "2024-05-03T08:10:00Z");
  failed.outcome = "instrument_failed";
  failed.reason = "timeout after 5 s";
  ASSERT_TRUE(db.recordAttempt(failed).ok());

  const auto series = *db.series(leaf);
  ASSERT_EQ(series.size(), 4u);
  EXPECT_EQ(series[0].job_id, "day-1");
  EXPECT_EQ(series[1].job_id, "day-1b");
  EXPECT_EQ(series[2].job_id, "day-2");
  EXPECT_EQ(series[3].job_id, "day-3");
  EXPECT_EQ(series[2].observation->area_m2, 0.0020);
  ASSERT_EQ(series[2].attempts.size(), 2u);
  EXPECT_EQ(series[2].attempts[0].record.candidate_id, 0);  // by time
  EXPECT_EQ(series[2].attempts[0].measurement->record.scalars[0].second, 0.61);
  EXPECT_EQ(series[2].attempts[1].measurement->record.scalars[0].second, 0.62);
  ASSERT_EQ(series[3].attempts.size(), 1u);
  EXPECT_FALSE(series[3].attempts[0].measurement.has_value());
  EXPECT_EQ(series[3].attempts[0].record.reason, "timeout after 5 s");
  EXPECT_TRUE(series[0].attempts.empty());
  EXPECT_FALSE(db.series(leaf + 1).ok());

  // lastObservations: the latest job that observed the plant (day-3), not the latest job (day-4).
  const int64_t leaf2 = *db.newLeaf(plant, "day-2");
  ObservationRecord o2;
  o2.job_id = "day-2";
  o2.leaf_id = leaf2;
  o2.area_m2 = 0.0005;
  ASSERT_TRUE(db.addObservation(o2).ok());
  const auto last = *db.lastObservations(plant);
  ASSERT_EQ(last.size(), 1u);
  EXPECT_EQ(last[0].job_id, "day-3");
  EXPECT_EQ(last[0].leaf_id, leaf);
  EXPECT_EQ(last[0].plant_id, plant);
  EXPECT_EQ(db.jobs()->front().job_id, "day-1");
  EXPECT_EQ(db.jobs()->back().job_id, "day-4");
}

// --- plant scans ------------------------------------------------------------------------------------------------

TEST_F(StudyDbTest, PlantScanRoundTripsBitForBitWithTheObservationsPointIndices) {
  int64_t plant = 0, leaf = 0;
  {
    StudyDb db = makeStudy(&plant, &leaf);
    const int64_t leaf2 = *db.newLeaf(plant, "day-1");
    const int64_t unrecorded = *db.newLeaf(plant, "day-1");
    ASSERT_TRUE(db.addPlantScan({"day-1", plant, scanPoints(40, 0.3f)}).ok());
    ASSERT_TRUE(db.addObservation(observation("day-1", leaf2, 7, {39, 0, 12, 13})).ok());
    ASSERT_TRUE(db.addObservation(observation("day-1", leaf, 6, {1, 2, 3})).ok());
    ASSERT_TRUE(db.addObservation(observation("day-1", unrecorded, 8, {})).ok());
    RawDb raw(path_);
    // The file's own layout: 12 bytes a point, 4 an index, NULL for none; little-endian float32 (1/3 of point 1).
    EXPECT_EQ(raw.scalar("SELECT point_count || ',' || length(points) FROM plant_scans"), "40,480");
    EXPECT_EQ(raw.scalar("SELECT hex(substr(points, 21, 4)) FROM plant_scans"), "ABAAAA3E");
    EXPECT_EQ(raw.scalar("SELECT hex(point_indices) FROM observations WHERE leaf_id = " + std::to_string(leaf)),
              "010000000200000003000000");
    EXPECT_EQ(raw.count("SELECT count(*) FROM observations WHERE point_indices IS NULL"), 1);
  }
  auto db = StudyDb::open(path_, kChamber, Mode::kRead);  // read back through a fresh connection
  ASSERT_TRUE(db.ok()) << db.error();
  const auto history = *db->lastPlantScan(plant);
  ASSERT_TRUE(history.has_value());
  EXPECT_EQ(history->scan.job_id, "day-1");
  EXPECT_EQ(history->scan.plant_id, plant);
  EXPECT_TRUE(sameBits(history->scan.points_m, scanPoints(40, 0.3f)));
  ASSERT_EQ(history->observations.size(), 3u);  // by leaf id
  EXPECT_EQ(history->observations[0].leaf_id, leaf);
  EXPECT_EQ(history->observations[0].point_indices, (std::vector<int32_t>{1, 2, 3}));
  EXPECT_EQ(history->observations[1].point_indices, (std::vector<int32_t>{39, 0, 12, 13}));  // in the order given
  EXPECT_EQ(history->observations[1].segment_id, 7);
  EXPECT_TRUE(history->observations[2].point_indices.empty());
  // The other readers carry the indices too.
  EXPECT_EQ(db->lastObservations(plant)->at(0).point_indices, (std::vector<int32_t>{1, 2, 3}));
  EXPECT_EQ(db->series(leaf)->at(0).observation->point_indices, (std::vector<int32_t>{1, 2, 3}));
}

TEST_F(StudyDbTest, LastPlantScanIsTheLatestEarlierJobByStartTimeNeverTheCurrentOne) {
  int64_t plant = 0, leaf = 0;
  StudyDb db = makeStudy(&plant, &leaf);  // day-1 started 2024-05-01T08:00:00Z
  PlantRecord other;
  other.label = "pot-2";
  const int64_t plant2 = *db.upsertPlant(other);
  EXPECT_FALSE(db.lastPlantScan(plant)->has_value());  // nothing scanned yet
  // Begun out of order; day-1b starts half a second after day-1 although its text sorts before it.
  ASSERT_TRUE(db.beginJob(job("day-3", "2024-05-03T08:00:00Z")).ok());
  ASSERT_TRUE(db.beginJob(job("day-1b", "2024-05-01T08:00:00.500Z")).ok());
  ASSERT_TRUE(db.beginJob(job("day-2", "2024-05-02T08:00:00Z")).ok());  // scans only pot-2
  ASSERT_TRUE(db.beginJob(job("day-4", "2024-05-04T08:00:00Z")).ok());
  const std::vector<std::pair<std::string, int>> scans = {{"day-3", 3}, {"day-1", 1}, {"day-4", 4}, {"day-1b", 2}};
  for (const auto& [job_id, n] : scans) {
    ASSERT_TRUE(db.addPlantScan({job_id, plant, scanPoints(n, static_cast<float>(n))}).ok()) << job_id;
    ASSERT_TRUE(db.addObservation(observation(job_id, leaf, n, {n - 1})).ok()) << job_id;
  }
  ASSERT_TRUE(db.addPlantScan({"day-2", plant2, scanPoints(9, 9.0f)}).ok());

  auto last = [&](const std::string& before) {
    auto r = db.lastPlantScan(plant, before);
    EXPECT_TRUE(r.ok()) << r.error();
    return r.ok() && r->has_value() ? (*r)->scan.job_id : std::string("none");
  };
  EXPECT_EQ(last(""), "day-4");
  EXPECT_EQ(last("day-4"), "day-3");   // the current job itself is left out
  EXPECT_EQ(last("day-3"), "day-1b");  // day-2 did not scan this plant
  EXPECT_EQ(last("day-2"), "day-1b");
  EXPECT_EQ(last("day-1b"), "day-1");  // by time, not by text
  EXPECT_EQ(last("day-1"), "none");
  const auto day3 = **db.lastPlantScan(plant, "day-4");
  EXPECT_TRUE(sameBits(day3.scan.points_m, scanPoints(3, 3.0f)));
  ASSERT_EQ(day3.observations.size(), 1u);
  EXPECT_EQ(day3.observations[0].job_id, "day-3");
  EXPECT_EQ(day3.observations[0].point_indices, (std::vector<int32_t>{2}));
  EXPECT_EQ((*db.lastPlantScan(plant2))->scan.points_m.size(), 9u);
  EXPECT_TRUE((*db.lastPlantScan(plant2))->observations.empty());

  auto unknown_job = db.lastPlantScan(plant, "day-9");
  ASSERT_FALSE(unknown_job.ok());
  EXPECT_NE(unknown_job.error().find("unknown job 'day-9'"), std::string::npos) << unknown_job.error();
  auto unknown_plant = db.lastPlantScan(plant2 + 10);
  ASSERT_FALSE(unknown_plant.ok());
  EXPECT_NE(unknown_plant.error().find("unknown plant"), std::string::npos) << unknown_plant.error();
}

TEST_F(StudyDbTest, InvalidScansAndPointIndicesAreRefusedAndStoreNothing) {
  int64_t plant = 0, leaf = 0;
  StudyDb db = makeStudy(&plant, &leaf);
  RawDb raw(path_);
  for (const float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                          -std::numeric_limits<float>::infinity()}) {
    auto points = scanPoints(10, 0.0f);
    points[6].y() = bad;
    Status refused = db.addPlantScan({"day-1", plant, points});
    ASSERT_FALSE(refused.ok()) << bad;
    EXPECT_NE(refused.error().find("point 6 is not finite"), std::string::npos) << refused.error();
  }
  EXPECT_FALSE(db.addPlantScan({"day-1", plant, {}}).ok());
  EXPECT_FALSE(db.addPlantScan({"day-9", plant, scanPoints(10, 0.0f)}).ok());
  EXPECT_FALSE(db.addPlantScan({"day-1", plant + 5, scanPoints(10, 0.0f)}).ok());
  EXPECT_EQ(raw.count("SELECT count(*) FROM plant_scans"), 0);

  ASSERT_TRUE(db.addPlantScan({"day-1", plant, scanPoints(10, 0.0f)}).ok());
  Status duplicate = db.addPlantScan({"day-1", plant, scanPoints(12, 1.0f)});
  ASSERT_FALSE(duplicate.ok());
  EXPECT_NE(duplicate.error().find("already stored a scan of this plant (10 points)"), std::string::npos)
      << duplicate.error();
  EXPECT_NE(duplicate.error().find("'day-1'"), std::string::npos) << duplicate.error();
  EXPECT_TRUE(sameBits((*db.lastPlantScan(plant))->scan.points_m, scanPoints(10, 0.0f)));  // the first one kept

  Status past = db.addObservation(observation("day-1", leaf, 1, {0, 9, 10}));
  ASSERT_FALSE(past.ok());
  EXPECT_NE(past.error().find("point index 10 is past the job's scan"), std::string::npos) << past.error();
  EXPECT_NE(past.error().find("(10 points)"), std::string::npos) << past.error();
  Status negative = db.addObservation(observation("day-1", leaf, 1, {3, -1}));
  ASSERT_FALSE(negative.ok());
  EXPECT_NE(negative.error().find("negative"), std::string::npos) << negative.error();
  EXPECT_EQ(raw.count("SELECT count(*) FROM observations"), 0);
  EXPECT_TRUE(db.addObservation(observation("day-1", leaf, 1, {0, 9})).ok());  // the last point is in range

  // Observations first, then the scan: a scan too small for the stored indices is refused too.
  ASSERT_TRUE(db.beginJob(job("day-2", "2024-05-02T08:00:00Z")).ok());
  ASSERT_TRUE(db.addObservation(observation("day-2", leaf, 1, {4, 20})).ok());
  Status small = db.addPlantScan({"day-2", plant, scanPoints(20, 0.0f)});
  ASSERT_FALSE(small.ok());
  EXPECT_NE(small.error().find("already names point 20"), std::string::npos) << small.error();
  EXPECT_TRUE(db.addPlantScan({"day-2", plant, scanPoints(21, 0.0f)}).ok());
  EXPECT_EQ(raw.count("SELECT count(*) FROM plant_scans"), 2);

  // The file refuses a blob that does not match its count, whoever writes it.
  EXPECT_FALSE(raw.exec("INSERT INTO plant_scans (job, plant_id, point_count, points) VALUES (1, 1, 2, x'00')"));
  EXPECT_FALSE(raw.exec("UPDATE observations SET point_indices = x'010203'"));
}

TEST_F(StudyDbTest, CsvExportParsesBackToTheStoredValues) {
  int64_t plant = 0, leaf = 0;
  StudyDb db = makeStudy(&plant, &leaf);
  ObservationRecord o;
  o.job_id = "day-1";
  o.leaf_id = leaf;
  o.segment_id = 6;
  o.centroid_m = {0.1, 0.2, 0.30000000000000004};  // needs all 17 digits to round-trip
  o.area_m2 = 0.00123;
  ASSERT_TRUE(db.addPlantScan({"day-1", plant, scanPoints(8, 0.0f)}).ok());
  o.point_indices = {5, 6, 7};
  ASSERT_TRUE(db.addObservation(o).ok());
  const int64_t unrecorded = *db.newLeaf(plant, "day-1");
  ASSERT_TRUE(db.addObservation(observation("day-1", unrecorded, 9, {})).ok());
  AttemptRecord a = attempt("day-1", plant, leaf, 0, "2024-05-01T08:10:00Z");
  a.outcome = "instrument_failed";
  a.reason = "said \"busy\", then\nnothing";  // a quote, a comma and a line break
  MeasurementRecord m = spectrum(0.5, "2024-05-01T08:10:01Z");
  m.y_values[2] = std::nan("");  // a lost sample
  m.scalars.emplace_back("fv_fm", std::nan(""));
  ASSERT_TRUE(db.recordAttempt(a, m).ok());
  ASSERT_TRUE(db.recordAttempt(attempt("day-1", plant, std::nullopt, 1, "2024-05-01T08:11:00Z")).ok());
  const fs::path out = dir_ / "csv";
  ASSERT_TRUE(db.exportCsv(out.string()).ok());

  const auto observations = readTable(out / "observations.csv");
  ASSERT_EQ(observations.size(), 2u);
  EXPECT_EQ(observations[0].at("job_started_utc"), "2024-05-01T08:00:00Z");
  EXPECT_EQ(observations[0].at("plant_label"), "pot-1");
  EXPECT_EQ(std::stoll(observations[0].at("leaf_id")), leaf);
  EXPECT_EQ(observations[0].at("segment_id"), "6");
  EXPECT_EQ(std::stod(observations[0].at("centroid_z_m")), 0.30000000000000004);
  EXPECT_EQ(std::stod(observations[0].at("area_m2")), 0.00123);
  EXPECT_EQ(observations[0].at("leaf_point_count"), "3");
  EXPECT_EQ(observations[1].at("leaf_point_count"), "");  // not recorded
  const auto scans = readTable(out / "plant_scans.csv");
  ASSERT_EQ(scans.size(), 1u);
  EXPECT_EQ(scans[0].at("job_id"), "day-1");
  EXPECT_EQ(scans[0].at("job_started_utc"), "2024-05-01T08:00:00Z");
  EXPECT_EQ(scans[0].at("plant_label"), "pot-1");
  EXPECT_EQ(scans[0].at("point_count"), "8");

  const auto attempts = readTable(out / "attempts.csv");
  ASSERT_EQ(attempts.size(), 2u);
  EXPECT_EQ(attempts[0].at("reason"), a.reason);
  EXPECT_EQ(attempts[0].at("outcome"), "instrument_failed");
  EXPECT_EQ(attempts[1].at("leaf_id"), "");         // no stable leaf
  EXPECT_EQ(attempts[1].at("measurement_id"), "");  // no measurement
  EXPECT_EQ(attempts[0].at("position_error_m"), "");

  const auto scalars = readTable(out / "scalars.csv");
  ASSERT_EQ(scalars.size(), 3u);
  EXPECT_EQ(scalars[0].at("name"), "chlorophyll_index");
  EXPECT_EQ(scalars[0].at("value"), "0.5");
  EXPECT_EQ(scalars[2].at("name"), "fv_fm");
  EXPECT_EQ(scalars[2].at("value"), "");  // NaN as empty
  EXPECT_EQ(scalars[0].at("job_id"), "day-1");

  const auto spectra = readTable(out / "spectra.csv");
  ASSERT_EQ(spectra.size(), 5u);
  for (size_t i = 0; i < spectra.size(); ++i) {
    EXPECT_EQ(spectra[i].at("point_index"), std::to_string(i));
    EXPECT_EQ(std::stod(spectra[i].at("x")), m.x_values[i]);
    EXPECT_EQ(spectra[i].at("x_unit"), "nm");
    if (i == 2) {
      EXPECT_EQ(spectra[i].at("y"), "");
    } else {
      EXPECT_EQ(std::stod(spectra[i].at("y")), m.y_values[i]);
    }
  }
  const auto measurements = readTable(out / "measurements.csv");
  ASSERT_EQ(measurements.size(), 1u);
  EXPECT_EQ(measurements[0].at("point_count"), "5");
  EXPECT_EQ(measurements[0].at("instrument"), "raman_sim");
  ASSERT_EQ(readTable(out / "leaves.csv").size(), 2u);
  EXPECT_EQ(readTable(out / "leaves.csv")[0].at("status"), "active");
  EXPECT_EQ(readTable(out / "jobs.csv")[0].at("ended_utc"), "");
  EXPECT_EQ(readTable(out / "plants.csv")[0].at("species"), "Arabidopsis thaliana");
}

TEST(StudyTime, UtcNowIsIsoAndTheCheckerRejectsOtherForms) {
  EXPECT_TRUE(isIsoUtc(utcNow())) << utcNow();
  EXPECT_TRUE(isIsoUtc("2024-05-01T08:30:00Z"));
  EXPECT_TRUE(isIsoUtc("2024-05-01T08:30:00.123456Z"));
  for (const char* bad : {"2024-05-01 08:30:00Z", "2024-05-01T08:30:00", "2024-05-01T08:30:00+02:00",
                          "2024-13-01T08:30:00Z", "2024-05-01T24:00:00Z", "2024-05-01T08:30:00.Z", ""}) {
    EXPECT_FALSE(isIsoUtc(bad)) << bad;
  }
}

// --- the study tool ---------------------------------------------------------------------------------------------

TEST_F(StudyDbTest, ToolInitListsSeriesExportAndExitCodes) {
  const std::string file = (dir_ / "tool.db").string();
  ToolRun init = runTool("init " + file + " --chamber growth-room-3", dir_);
  ASSERT_EQ(init.exit_code, 0) << init.err;
  ToolRun again = runTool("init " + file + " --chamber growth-room-3", dir_);
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_NE(again.err.find("already exists"), std::string::npos) << again.err;
  {
    auto db = StudyDb::open(file, "growth-room-3", Mode::kWrite);
    ASSERT_TRUE(db.ok()) << db.error();
    PlantRecord p;
    p.label = "pot-7";
    const int64_t plant = *db->upsertPlant(p);
    ASSERT_TRUE(db->beginJob(job("job-x", "2024-05-01T08:00:00Z")).ok());
    const int64_t leaf = *db->newLeaf(plant, "job-x");
    ASSERT_TRUE(db->addPlantScan({"job-x", plant, scanPoints(300, 0.0f)}).ok());
    std::vector<int32_t> indices(123);
    for (size_t i = 0; i < indices.size(); ++i) indices[i] = static_cast<int32_t>(2 * i);
    ASSERT_TRUE(db->addObservation(observation("job-x", leaf, 5, indices)).ok());
    ASSERT_TRUE(db->recordAttempt(attempt("job-x", plant, leaf, 0, "2024-05-01T08:05:00Z"),
                                  spectrum(0.75, "2024-05-01T08:05:00Z"))
                    .ok());
  }
  ToolRun plants = runTool("plants " + file, dir_);
  EXPECT_EQ(plants.exit_code, 0) << plants.err;
  EXPECT_NE(plants.out.find("pot-7"), std::string::npos) << plants.out;
  ToolRun jobs = runTool("jobs " + file, dir_);
  EXPECT_NE(jobs.out.find("job-x"), std::string::npos) << jobs.out;
  ToolRun leaves = runTool("leaves " + file, dir_);
  EXPECT_NE(leaves.out.find("active"), std::string::npos) << leaves.out;
  ToolRun series = runTool("series " + file + " --leaf 1", dir_);
  EXPECT_EQ(series.exit_code, 0) << series.err;
  EXPECT_NE(series.out.find("chlorophyll_index=0.75"), std::string::npos) << series.out;
  EXPECT_NE(series.out.find("points"), std::string::npos) << series.out;  // how many scan points formed the leaf
  EXPECT_NE(series.out.find("  123  "), std::string::npos) << series.out;
  ToolRun exported = runTool("export " + file + " --csv " + (dir_ / "out").string(), dir_);
  EXPECT_EQ(exported.exit_code, 0) << exported.err;
  EXPECT_EQ(readTable(dir_ / "out" / "scalars.csv").size(), 2u);
  EXPECT_EQ(readTable(dir_ / "out" / "plant_scans.csv").at(0).at("point_count"), "300");

  // Failures: 1. Usage errors: 2.
  ToolRun unknown_leaf = runTool("series " + file + " --leaf 99", dir_);
  EXPECT_EQ(unknown_leaf.exit_code, 1);
  EXPECT_NE(unknown_leaf.err.find("unknown leaf 99"), std::string::npos) << unknown_leaf.err;
  ToolRun missing = runTool("plants " + (dir_ / "missing.db").string(), dir_);
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("no such study file"), std::string::npos) << missing.err;
  ToolRun other = runTool("jobs " + file + " --chamber chamber-Z", dir_);
  EXPECT_EQ(other.exit_code, 1);
  EXPECT_NE(other.err.find("'chamber-Z'"), std::string::npos) << other.err;
  {
    RawDb raw(file);
    ASSERT_TRUE(raw.exec("PRAGMA user_version = 9"));
  }
  ToolRun newer = runTool("jobs " + file, dir_);
  EXPECT_EQ(newer.exit_code, 1);
  EXPECT_NE(newer.err.find("schema version 9"), std::string::npos) << newer.err;
  EXPECT_EQ(runTool("", dir_).exit_code, 2);
  EXPECT_EQ(runTool("frobnicate " + file, dir_).exit_code, 2);
  EXPECT_EQ(runTool("init " + (dir_ / "x.db").string(), dir_).exit_code, 2);  // no --chamber
  EXPECT_EQ(runTool("series " + file, dir_).exit_code, 2);                    // no --leaf
  EXPECT_EQ(runTool("export " + file, dir_).exit_code, 2);                    // no --csv
  EXPECT_EQ(runTool("plants", dir_).exit_code, 2);                            // no FILE
  EXPECT_EQ(runTool("--help", dir_).exit_code, 0);
}

}  // namespace
