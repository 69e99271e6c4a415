#include "leaf_probe/probing/results_log.h"

#include <filesystem>
#include <iomanip>
#include <sstream>

namespace leaf_probe {

namespace {

constexpr const char* kHeader =
    "plant,segment,candidate,target_x_m,target_y_m,target_z_m,normal_x,normal_y,normal_z,q1,q2,q3,q4,q5,q6,"
    "outcome,reason,connect_ms,search_ms,smoothing_ms,total_ms,tool_travel_m,elbow_travel_m,"
    "position_error_m,angle_error_deg,motion_s,long_move,probe,job_id,leaf_id,time_utc,true_leaf";
constexpr size_t kColumns = 32;
// Older files (before the leaf id and clock time, before the identity columns, before motion_s and long_move) are
// read back (resume) and rewritten with the current header.
constexpr const char* kHeaderV3 =
    "plant,segment,candidate,target_x_m,target_y_m,target_z_m,normal_x,normal_y,normal_z,q1,q2,q3,q4,q5,q6,"
    "outcome,reason,connect_ms,search_ms,smoothing_ms,total_ms,tool_travel_m,elbow_travel_m,"
    "position_error_m,angle_error_deg,motion_s,long_move,probe,job_id";
constexpr size_t kColumnsV3 = 29;
constexpr const char* kHeaderV2 =
    "plant,segment,candidate,target_x_m,target_y_m,target_z_m,normal_x,normal_y,normal_z,q1,q2,q3,q4,q5,q6,"
    "outcome,reason,connect_ms,search_ms,smoothing_ms,total_ms,tool_travel_m,elbow_travel_m,"
    "position_error_m,angle_error_deg,motion_s,long_move";
constexpr size_t kColumnsV2 = 27;
constexpr const char* kHeaderV1 =
    "plant,segment,candidate,target_x_m,target_y_m,target_z_m,normal_x,normal_y,normal_z,q1,q2,q3,q4,q5,q6,"
    "outcome,reason,connect_ms,search_ms,smoothing_ms,total_ms,tool_travel_m,elbow_travel_m,"
    "position_error_m,angle_error_deg";
constexpr size_t kColumnsV1 = 25;
// measurements.csv: tidy long format (one row per scalar and per spectrum sample) for pandas and R.
constexpr const char* kReadingsHeader =
    "time_utc,job_id,plant,segment,candidate,leaf_id,instrument,kind,name,x,x_unit,y,y_unit";

std::string csvQuote(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return out + "\"";
}

std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        fields.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        fields.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  return fields;
}

std::optional<double> parseOptional(const std::string& text) {
  if (text.empty()) return std::nullopt;
  return std::stod(text);
}

}  // namespace

const char* toString(ProbeOutcome outcome) {
  switch (outcome) {
    case ProbeOutcome::kProbed:
      return "probed";
    case ProbeOutcome::kUnreachable:
      return "unreachable";
    case ProbeOutcome::kNoPath:
      return "no_path";
    case ProbeOutcome::kExecutionFailed:
      return "execution_failed";
    case ProbeOutcome::kSkipped:
      return "skipped";
    case ProbeOutcome::kInstrumentFailed:
      return "instrument_failed";
  }
  return "skipped";
}

std::optional<ProbeOutcome> probeOutcomeFromString(const std::string& text) {
  for (ProbeOutcome o : {ProbeOutcome::kProbed, ProbeOutcome::kUnreachable, ProbeOutcome::kNoPath,
                         ProbeOutcome::kExecutionFailed, ProbeOutcome::kSkipped, ProbeOutcome::kInstrumentFailed}) {
    if (text == toString(o)) return o;
  }
  return std::nullopt;
}

bool ResultsLog::isAttemptsHeader(const std::string& first_line) {
  return first_line == kHeader || first_line == kHeaderV3 || first_line == kHeaderV2 || first_line == kHeaderV1;
}

Result<std::vector<ProbeAttempt>> ResultsLog::readCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Error{path + ": cannot open"};
  std::string line;
  if (!std::getline(in, line) || !isAttemptsHeader(line)) {
    return Error{path + ": not a probe attempts file (header differs)"};
  }
  const size_t columns = line == kHeader     ? kColumns
                         : line == kHeaderV3 ? kColumnsV3
                         : line == kHeaderV2 ? kColumnsV2
                                             : kColumnsV1;
  std::vector<ProbeAttempt> attempts;
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty()) continue;
    const auto f = splitCsvLine(line);
    const std::string where = path + ":" + std::to_string(line_number) + ": ";
    // A last line cut short by a crash is dropped (its attempt is redone on resume), anything else is an error.
    if (f.size() != columns) {
      if (in.peek() == EOF) break;
      return Error{where + "expected " + std::to_string(columns) + " columns, found " + std::to_string(f.size())};
    }
    try {
      ProbeAttempt a;
      a.plant_id = std::stoi(f[0]);
      a.segment_id = std::stoi(f[1]);
      a.candidate_id = std::stoi(f[2]);
      a.target_m = {std::stod(f[3]), std::stod(f[4]), std::stod(f[5])};
      a.normal = {std::stod(f[6]), std::stod(f[7]), std::stod(f[8])};
      if (!f[9].empty()) {
        JointVector q;
        for (int j = 0; j < kNumJoints; ++j) q[j] = std::stod(f[9 + j]);
        a.joint_goal = q;
      }
      auto outcome = probeOutcomeFromString(f[15]);
      if (!outcome) return Error{where + "unknown outcome '" + f[15] + "'"};
      a.outcome = *outcome;
      a.reason = f[16];
      a.planning = {std::stod(f[17]), std::stod(f[18]), std::stod(f[19]), std::stod(f[20])};
      a.tool_travel_m = std::stod(f[21]);
      a.elbow_travel_m = std::stod(f[22]);
      a.position_error_m = parseOptional(f[23]);
      a.angle_error_deg = parseOptional(f[24]);
      if (columns >= kColumnsV2) {
        a.motion_s = std::stod(f[25]);
        a.long_move = f[26];
      }
      if (columns >= kColumnsV3) {
        a.probe = f[27];
        a.job_id = f[28];
      }
      if (columns >= kColumns) {
        a.leaf_id = f[29].empty() ? -1 : std::stoll(f[29]);
        a.time_utc = f[30];
        a.true_leaf = f[31];
      }
      attempts.push_back(a);
    } catch (const std::exception&) {
      return Error{where + "malformed number"};
    }
  }
  return attempts;
}

Result<ResultsLog> ResultsLog::open(const std::string& dir, bool resume, JobRowIdentity identity) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Error{dir + ": cannot create results folder: " + ec.message()};
  ResultsLog log;
  log.identity_ = std::move(identity);
  log.path_ = (std::filesystem::path(dir) / "probe_attempts.csv").string();
  const bool exists = std::filesystem::exists(log.path_);
  if (exists && !resume) {
    return Error{log.path_ + " exists: resume the job or choose another results folder (nothing is overwritten)",
                 ErrorCode::kInvalidInput};
  }
  if (!exists && resume) {
    return Error{"nothing to resume in " + dir + " (no probe_attempts.csv): check the folder, or start a new job there",
                 ErrorCode::kInvalidInput};
  }
  if (exists) {
    auto previous = readCsv(log.path_);
    if (!previous) return Error{previous.error()};
    // Rewritten without a possibly truncated last line: to a temporary file renamed over the old one, so that a crash
    // during the rewrite leaves the old rows, never a half-written file.
    const std::string rewritten = log.path_ + ".rewrite";
    log.out_.open(rewritten, std::ios::trunc);
    log.out_ << kHeader << '\n';
    for (const auto& a : *previous) {
      if (auto status = log.append(a); !status) return Error{status.error()};
    }
    log.earlier_rows_ = log.attempts_.size();
    log.done_.clear();  // their numbers are those of the earlier scan
    log.out_.close();
    if (!log.out_) return Error{rewritten + ": write failed (disk full?)"};
    std::error_code rename_error;
    std::filesystem::rename(rewritten, log.path_, rename_error);
    if (rename_error) return Error{log.path_ + ": cannot replace: " + rename_error.message()};
    log.out_.clear();
    log.out_.open(log.path_, std::ios::app);
  } else {
    log.out_.open(log.path_, std::ios::out);
    log.out_ << kHeader << '\n';
    log.out_.flush();
  }
  if (!log.out_) return Error{log.path_ + ": cannot write"};
  return log;
}

Status ResultsLog::appendReading(const ProbeAttempt& a) {
  const std::string path = (std::filesystem::path(path_).parent_path() / "measurements.csv").string();
  if (!readings_.is_open()) {
    const bool fresh = !std::filesystem::exists(path);
    readings_.open(path, std::ios::app);
    if (fresh) readings_ << kReadingsHeader << '\n';
  }
  const InstrumentReading& r = *a.reading;
  const std::string time = r.stamp_unix_s > 0.0 ? isoUtc(r.stamp_unix_s) : a.time_utc;
  std::ostringstream rows;
  rows << std::setprecision(9);
  auto key = [&](const char* kind, const std::string& name) {
    rows << time << ',' << csvQuote(a.job_id) << ',' << a.plant_id << ',' << a.segment_id << ',' << a.candidate_id
         << ',';
    if (a.leaf_id >= 0) rows << a.leaf_id;
    rows << ',' << csvQuote(r.instrument) << ',' << kind << ',' << csvQuote(name) << ',';
  };
  for (const ReadingScalar& s : r.scalars) {
    key("scalar", s.name);
    rows << ",," << s.value << ',' << csvQuote(s.unit) << '\n';
  }
  for (size_t i = 0; i < r.x.size() && i < r.y.size(); ++i) {
    key("spectrum", r.y_name);
    rows << r.x[i] << ',' << csvQuote(r.x_unit) << ',' << r.y[i] << ',' << csvQuote(r.y_unit) << '\n';
  }
  readings_ << rows.str();
  readings_.flush();
  if (!readings_) return Error{path + ": write failed (disk full?)"};
  return Status::Ok();
}

Status ResultsLog::append(const ProbeAttempt& attempt) {
  ProbeAttempt a = attempt;
  if (a.probe.empty()) a.probe = identity_.probe;
  if (a.job_id.empty()) a.job_id = identity_.job_id;
  std::ostringstream row;
  row << std::setprecision(9);
  row << a.plant_id << ',' << a.segment_id << ',' << a.candidate_id << ',' << a.target_m.x() << ',' << a.target_m.y()
      << ',' << a.target_m.z() << ',' << a.normal.x() << ',' << a.normal.y() << ',' << a.normal.z();
  for (int j = 0; j < kNumJoints; ++j) {
    row << ',';
    if (a.joint_goal) row << (*a.joint_goal)[j];
  }
  row << ',' << toString(a.outcome) << ',' << csvQuote(a.reason) << ',' << a.planning.connect_ms << ','
      << a.planning.search_ms << ',' << a.planning.smoothing_ms << ',' << a.planning.total_ms << ',' << a.tool_travel_m
      << ',' << a.elbow_travel_m << ',';
  if (a.position_error_m) row << *a.position_error_m;
  row << ',';
  if (a.angle_error_deg) row << *a.angle_error_deg;
  if (a.time_utc.empty()) a.time_utc = utcNow();
  row << ',' << a.motion_s << ',' << csvQuote(a.long_move) << ',' << csvQuote(a.probe) << ',' << csvQuote(a.job_id)
      << ',';
  if (a.leaf_id >= 0) row << a.leaf_id;
  row << ',' << a.time_utc << ',' << csvQuote(a.true_leaf);
  out_ << row.str() << '\n';
  out_.flush();
  if (!out_) return Error{path_ + ": write failed (disk full?)"};
  if (a.reading && !(a.reading->x.empty() && a.reading->scalars.empty())) {
    if (auto status = appendReading(a); !status) return status;
  }
  if (mirror_) {
    if (auto status = mirror_(a); !status) return status;
  }
  attempts_.push_back(a);
  // An attempt cut short while the arm moved (cancelled, robot lost, protective stop) said nothing about its target:
  // a resumed job tries it again.
  if (a.outcome != ProbeOutcome::kExecutionFailed) done_.insert(a.key());
  return Status::Ok();
}

}  // namespace leaf_probe
