// StudyDb::exportCsv: tidy CSVs for pandas and R (docs/study.md lists the files and their columns). RFC 4180
// quoting, a header row, one observation/attempt/measurement/scalar/spectrum point per row, an unknown value
// (NULL, NaN) as an empty cell, numbers in their shortest round-trip form, times as stored (ISO-8601 UTC).
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "leaf_probe/study/study_db.h"
#include "sqlite_statement.h"
#include "study_internal.h"

namespace leaf_probe::study {

namespace fs = std::filesystem;
using detail::Statement;

namespace {

/// A cell quoted when it holds a separator, a quote or a line break (RFC 4180), quotes doubled.
std::string csvText(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + '"';
}

/// Shortest text that reads back as the same double; NaN and infinities (unknown) are empty.
std::string csvNumber(double value) {
  if (!std::isfinite(value)) return "";
  constexpr int kMaxChars = 32;
  char buffer[kMaxChars];
  const auto result = std::to_chars(buffer, buffer + kMaxChars, value);
  return std::string(buffer, result.ptr);
}

class CsvFile {
 public:
  /// Written under a temporary name and renamed when complete: a reader never sees half a file.
  explicit CsvFile(const fs::path& path) : path_(path), temporary_(path.string() + ".partial"), out_(temporary_) {}
  bool open() const { return out_.good(); }
  void row(const std::vector<std::string>& cells) {
    for (size_t i = 0; i < cells.size(); ++i) out_ << (i ? "," : "") << cells[i];
    out_ << '\n';
  }
  Status close() {
    out_.close();
    if (!out_) return Error{"cannot write " + temporary_.string()};
    std::error_code ec;
    fs::rename(temporary_, path_, ec);
    if (ec) return Error{"cannot rename " + temporary_.string() + " to " + path_.string() + ": " + ec.message()};
    return Status::Ok();
  }

 private:
  fs::path path_, temporary_;
  std::ofstream out_;
};

/// Every row of `sql` with its column names as the header.
Status queryToCsv(sqlite3* db, const std::string& sql, const fs::path& path) {
  Statement q(db, sql.c_str());
  if (Status s = q.status("preparing " + path.filename().string()); !s) return s;
  CsvFile file(path);
  if (!file.open()) return Error{"cannot write " + path.string()};
  std::vector<std::string> cells;
  for (int c = 0; c < q.columnCount(); ++c) cells.push_back(csvText(q.columnName(c)));
  file.row(cells);
  while (q.next()) {
    cells.clear();
    for (int c = 0; c < q.columnCount(); ++c) {
      switch (q.columnType(c)) {
        case SQLITE_NULL:
          cells.emplace_back();
          break;
        case SQLITE_INTEGER:
          cells.push_back(std::to_string(q.int64(c)));
          break;
        case SQLITE_FLOAT:
          cells.push_back(csvNumber(q.real(c)));
          break;
        default:
          cells.push_back(csvText(q.text(c)));
      }
    }
    file.row(cells);
  }
  if (Status s = q.status("reading " + path.filename().string()); !s) return s;
  return file.close();
}

// The joins that give every row its job, start time and plant, so each file stands alone in pandas or R.
constexpr char kJobOrder[] = "julianday(j.started_utc), j.id";

Status spectraToCsv(sqlite3* db, const fs::path& path) {
  const std::string sql =
      "SELECT m.id, a.id, j.job_id, j.started_utc, a.plant_id, a.leaf_id, m.instrument, m.x_unit, m.y_unit, "
      "m.x_values, m.y_values FROM measurements m JOIN attempts a ON a.id = m.attempt_id JOIN jobs j ON j.id = a.job "
      "ORDER BY " +
      std::string(kJobOrder) + ", julianday(a.time_utc), a.id";
  Statement q(db, sql.c_str());
  CsvFile file(path);
  if (!file.open()) return Error{"cannot write " + path.string()};
  file.row({"measurement_id", "attempt_id", "job_id", "job_started_utc", "plant_id", "leaf_id", "instrument",
            "point_index", "x", "x_unit", "y", "y_unit"});
  while (q.next()) {
    const std::vector<double> x = decodeFloat64(q.blob(9)), y = decodeFloat64(q.blob(10));
    const std::vector<std::string> head = {std::to_string(q.int64(0)), std::to_string(q.int64(1)),
                                           csvText(q.text(2)),         csvText(q.text(3)),
                                           std::to_string(q.int64(4)), q.isNull(5) ? "" : std::to_string(q.int64(5)),
                                           csvText(q.text(6))};
    const std::string x_unit = csvText(q.text(7)), y_unit = csvText(q.text(8));
    for (size_t i = 0; i < x.size() && i < y.size(); ++i) {
      std::vector<std::string> cells = head;
      cells.insert(cells.end(), {std::to_string(i), csvNumber(x[i]), x_unit, csvNumber(y[i]), y_unit});
      file.row(cells);
    }
  }
  if (Status s = q.status("reading spectra"); !s) return s;
  return file.close();
}

}  // namespace

Status StudyDb::exportCsv(const std::string& dir) const {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return impl_->fail("cannot create " + dir + ": " + ec.message());
  const std::string order(kJobOrder);
  const std::string attempt_joins =
      " JOIN attempts a ON a.id = m.attempt_id JOIN jobs j ON j.id = a.job JOIN plants p ON p.id = a.plant_id ";
  const std::vector<std::pair<std::string, std::string>> files = {
      {"plants.csv",
       "SELECT id AS plant_id, label AS plant_label, species, pot_x_m, pot_y_m, pot_z_m FROM plants ORDER BY id"},
      {"leaves.csv",
       "SELECT l.id AS leaf_id, l.plant_id, p.label AS plant_label, l.status, f.job_id AS first_seen_job, "
       "f.started_utc AS first_seen_utc, s.job_id AS last_seen_job, s.started_utc AS last_seen_utc FROM leaves l "
       "JOIN plants p ON p.id = l.plant_id JOIN jobs f ON f.id = l.first_seen_job JOIN jobs s ON s.id = "
       "l.last_seen_job ORDER BY l.id"},
      {"jobs.csv",
       "SELECT j.job_id, j.config_hash, j.started_utc, j.ended_utc, j.status, j.summary_json FROM jobs j "
       "ORDER BY " +
           order},
      {"observations.csv",
       "SELECT j.job_id, j.started_utc AS job_started_utc, o.plant_id, p.label AS plant_label, o.leaf_id, "
       "o.segment_id, o.centroid_x_m, o.centroid_y_m, o.centroid_z_m, o.normal_x, o.normal_y, o.normal_z, o.area_m2, "
       // How many scan points formed the leaf (empty: not recorded); the indices and points stay in the study.
       "length(o.point_indices) / 4 AS leaf_point_count "
       "FROM observations o JOIN jobs j ON j.id = o.job JOIN plants p ON p.id = o.plant_id ORDER BY " +
           order + ", o.plant_id, o.leaf_id"},
      {"plant_scans.csv",
       "SELECT j.job_id, j.started_utc AS job_started_utc, s.plant_id, p.label AS plant_label, s.point_count FROM "
       "plant_scans s JOIN jobs j ON j.id = s.job JOIN plants p ON p.id = s.plant_id ORDER BY " +
           order + ", s.plant_id"},
      {"attempts.csv",
       "SELECT a.id AS attempt_id, j.job_id, j.started_utc AS job_started_utc, a.time_utc, a.plant_id, p.label AS "
       "plant_label, a.leaf_id, a.segment_id, a.candidate_id, a.target_x_m, a.target_y_m, a.target_z_m, a.normal_x, "
       "a.normal_y, a.normal_z, a.outcome, a.reason, a.position_error_m, a.angle_error_deg, m.id AS measurement_id "
       "FROM attempts a JOIN jobs j ON j.id = a.job JOIN plants p ON p.id = a.plant_id LEFT JOIN measurements m ON "
       "m.attempt_id = a.id ORDER BY " +
           order + ", julianday(a.time_utc), a.id"},
      {"measurements.csv",
       "SELECT m.id AS measurement_id, a.id AS attempt_id, j.job_id, j.started_utc AS job_started_utc, m.time_utc, "
       "a.plant_id, p.label AS plant_label, a.leaf_id, m.instrument, m.x_unit, m.y_unit, m.point_count, m.raw_path "
       "FROM measurements m" +
           attempt_joins + "ORDER BY " + order + ", julianday(a.time_utc), a.id"},
      {"scalars.csv",
       "SELECT m.id AS measurement_id, a.id AS attempt_id, j.job_id, j.started_utc AS job_started_utc, m.time_utc, "
       "a.plant_id, p.label AS plant_label, a.leaf_id, m.instrument, s.name, s.value FROM measurement_scalars s JOIN "
       "measurements m ON m.id = s.measurement_id" +
           attempt_joins + "ORDER BY " + order + ", julianday(a.time_utc), a.id, s.rowid"},
  };
  // One read transaction: every file shows the same snapshot, even while a job is writing.
  detail::Transaction snapshot(impl_->db);
  if (Status s = snapshot.begin(detail::Transaction::Kind::kRead); !s) return impl_->fail(s.error());
  for (const auto& [name, sql] : files) {
    if (Status s = queryToCsv(impl_->db, sql, fs::path(dir) / name); !s) return impl_->fail(s.error());
  }
  if (Status s = spectraToCsv(impl_->db, fs::path(dir) / "spectra.csv"); !s) return impl_->fail(s.error());
  return Status::Ok();
}

}  // namespace leaf_probe::study
