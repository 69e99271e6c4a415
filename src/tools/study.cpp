// study: create, list and export a study database (docs/study.md).
//   study init FILE --chamber NAME
//   study plants|leaves|jobs FILE [--chamber NAME]
//   study series FILE --leaf ID [--chamber NAME]
//   study table FILE [--scalar chlorophyll_index] [--chamber NAME]
//   study export FILE --csv DIR [--chamber NAME]
// Lists print aligned text tables on stdout. Every command but init opens the file read-only; --chamber, when
// given, must be the study's. Exit status: 0 done, 1 the study cannot be read or written, 2 bad arguments.
#include <algorithm>
#include <boost/program_options.hpp>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "command_line.h"
#include "leaf_probe/common/format.h"
#include "leaf_probe/study/study_db.h"

namespace po = boost::program_options;
using namespace leaf_probe::study;

namespace {

using leaf_probe::formatFixedOrDash;

constexpr int kExitFailed = 1;
using leaf_probe::tools::kExitUsage;
constexpr char kName[] = "study";
constexpr double kCm2PerM2 = 1e4;
constexpr int kColumnGap = 2;

using Row = std::vector<std::string>;

/// Columns padded to their widest cell.
void printTable(const Row& header, const std::vector<Row>& rows) {
  std::vector<size_t> width(header.size());
  for (size_t c = 0; c < header.size(); ++c) width[c] = header[c].size();
  for (const Row& row : rows) {
    for (size_t c = 0; c < row.size() && c < width.size(); ++c) width[c] = std::max(width[c], row[c].size());
  }
  auto print = [&](const Row& row) {
    std::string line;
    for (size_t c = 0; c < row.size(); ++c) {
      line += row[c];
      if (c + 1 < row.size()) line += std::string(width[c] - row[c].size() + kColumnGap, ' ');
    }
    std::cout << line << "\n";
  };
  print(header);
  for (const Row& row : rows) print(row);
}

std::string shortest(double value) {
  if (!std::isfinite(value)) return "nan";
  std::ostringstream os;
  os << value;
  return os.str();
}

std::string orDash(const std::string& text) { return text.empty() ? "-" : text; }

int fail(const std::string& message) {
  std::cerr << kName << ": " << message << "\n";
  return kExitFailed;
}

int listPlants(const StudyDb& db) {
  auto plants = db.plants();
  if (!plants) return fail(plants.error());
  std::vector<Row> rows;
  for (const PlantRecord& p : *plants) {
    rows.push_back({std::to_string(p.id), p.label, orDash(p.species), formatFixedOrDash(p.pot_position_m.x(), 3),
                    formatFixedOrDash(p.pot_position_m.y(), 3), formatFixedOrDash(p.pot_position_m.z(), 3)});
  }
  printTable({"id", "label", "species", "pot_x_m", "pot_y_m", "pot_z_m"}, rows);
  return 0;
}

int listLeaves(const StudyDb& db) {
  auto leaves = db.leaves();
  auto plants = db.plants();
  if (!leaves) return fail(leaves.error());
  if (!plants) return fail(plants.error());
  std::map<int64_t, std::string> label;
  for (const PlantRecord& p : *plants) label[p.id] = p.label;
  std::vector<Row> rows;
  for (const LeafRecord& l : *leaves) {
    rows.push_back({std::to_string(l.id), std::to_string(l.plant_id), label[l.plant_id], toString(l.status),
                    l.first_seen_job, l.last_seen_job});
  }
  printTable({"id", "plant", "plant_label", "status", "first_seen_job", "last_seen_job"}, rows);
  return 0;
}

int listJobs(const StudyDb& db) {
  auto jobs = db.jobs();
  if (!jobs) return fail(jobs.error());
  std::vector<Row> rows;
  for (const JobRecord& j : *jobs) {
    rows.push_back({j.job_id, j.started_utc, orDash(j.ended_utc), j.status, orDash(j.config_hash)});
  }
  printTable({"job_id", "started_utc", "ended_utc", "status", "config_hash"}, rows);
  return 0;
}

int printSeries(const StudyDb& db, int64_t leaf_id) {
  auto series = db.series(leaf_id);
  if (!series) return fail(series.error());
  auto leaves = db.leaves();
  if (!leaves) return fail(leaves.error());
  for (const LeafRecord& l : *leaves) {
    if (l.id != leaf_id) continue;
    std::cout << "leaf " << l.id << " of plant " << l.plant_id << ": " << toString(l.status) << ", first seen in "
              << l.first_seen_job << ", last seen in " << l.last_seen_job << "\n";
  }
  std::vector<Row> rows;
  for (const SeriesEntry& e : *series) {
    Row row = {e.job_id, e.job_started_utc};
    if (e.observation) {
      const ObservationRecord& o = *e.observation;
      row.insert(row.end(), {std::to_string(o.segment_id), formatFixedOrDash(o.area_m2 * kCm2PerM2, 2),
                             o.point_indices.empty() ? "-" : std::to_string(o.point_indices.size()),
                             formatFixedOrDash(o.centroid_m.x(), 3) + "," + formatFixedOrDash(o.centroid_m.y(), 3) +
                                 "," + formatFixedOrDash(o.centroid_m.z(), 3)});
    } else {
      row.insert(row.end(), {"-", "-", "-", "not seen"});
    }
    std::string attempts;
    for (const StoredAttempt& a : e.attempts) {
      if (!attempts.empty()) attempts += "; ";
      attempts += a.record.outcome;
      if (!a.record.reason.empty()) attempts += " (" + a.record.reason + ")";
      if (a.measurement) {
        for (const auto& [name, value] : a.measurement->record.scalars) attempts += " " + name + "=" + shortest(value);
      }
    }
    row.push_back(orDash(attempts));
    rows.push_back(row);
  }
  printTable({"job_id", "job_started_utc", "segment", "area_cm2", "points", "centroid_m", "attempts"}, rows);
  return 0;
}

/// One row per leaf: its plant and status, how many jobs saw it and, per job (in start order), the scalar measured
/// on it ("." seen, not measured; " " not seen).
int printTable(const StudyDb& db, const std::string& scalar) {
  auto jobs = db.jobs();
  if (!jobs) return fail(jobs.error());
  auto leaves = db.leaves();
  if (!leaves) return fail(leaves.error());
  Row header{"leaf", "plant", "status", "seen"};
  for (size_t j = 0; j < jobs->size(); ++j) header.push_back("job " + std::to_string(j + 1));
  std::vector<Row> rows;
  size_t measured_every_job = 0;
  for (const LeafRecord& leaf : *leaves) {
    auto series = db.series(leaf.id);
    if (!series) return fail(series.error());
    std::map<std::string, const SeriesEntry*> by_job;
    for (const SeriesEntry& e : *series) by_job[e.job_id] = &e;
    Row row{std::to_string(leaf.id), std::to_string(leaf.plant_id), toString(leaf.status), ""};
    size_t seen = 0, measured = 0;
    for (const JobRecord& job : *jobs) {
      auto it = by_job.find(job.job_id);
      if (it == by_job.end() || !it->second->observation) {
        row.push_back(" ");
        continue;
      }
      ++seen;
      std::string cell = ".";
      for (const StoredAttempt& a : it->second->attempts) {
        if (!a.measurement) continue;
        for (const auto& [name, value] : a.measurement->record.scalars) {
          if (name == scalar) cell = formatFixedOrDash(value, 3);
        }
      }
      measured += cell != ".";
      row.push_back(cell);
    }
    row[3] = std::to_string(seen) + "/" + std::to_string(jobs->size());
    measured_every_job += measured == jobs->size() && !jobs->empty();
    rows.push_back(row);
  }
  printTable(header, rows);
  std::cout << leaves->size() << " leaves over " << jobs->size() << " job(s); " << measured_every_job << " measured ("
            << scalar << ") in every job\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string command, file, chamber, csv_dir, scalar;
  int64_t leaf = 0;
  po::options_description options(
      "study: a study database (one SQLite file per chamber: plants, leaves, jobs, observations, attempts and "
      "measurements)\n"
      "  study init FILE --chamber NAME\n"
      "  study plants|leaves|jobs FILE\n"
      "  study series FILE --leaf ID\n"
      "  study table FILE [--scalar NAME]   (per leaf: the jobs that saw it and the scalar measured in each)\n"
      "  study export FILE --csv DIR\n"
      "Options");
  options.add_options()("help,h", "show this help")("chamber", po::value(&chamber),
                                                    "chamber or scene name (init: required; else: must match)")(
      "leaf", po::value(&leaf), "stable leaf id (series)")("csv", po::value(&csv_dir),
                                                           "folder for the CSV files (export)")(
      "scalar", po::value(&scalar)->default_value("chlorophyll_index"), "the measured scalar shown (table)");
  po::options_description hidden;
  hidden.add_options()("command", po::value(&command))("file", po::value(&file));
  po::positional_options_description positional;
  positional.add("command", 1).add("file", 1);
  po::variables_map vm;
  auto usage = [&](const std::string& message) {
    std::cerr << kName << ": " << message << "\n" << options << "\n";
    return kExitUsage;
  };
  if (const std::optional<int> exit =
          leaf_probe::tools::parseCommandLine(argc, argv, kName, options, vm, &hidden, &positional)) {
    return *exit;
  }
  static const std::vector<std::string> kCommands = {"init", "plants", "leaves", "jobs", "series", "table", "export"};
  if (command.empty()) return usage("no command given");
  if (std::find(kCommands.begin(), kCommands.end(), command) == kCommands.end()) {
    return usage("unknown command '" + command + "'");
  }
  if (file.empty()) return usage(command + ": no study FILE given");
  if (command == "init" && chamber.empty()) return usage("init: --chamber NAME is required");
  if (command == "series" && !vm.count("leaf")) return usage("series: --leaf ID is required");
  if (command == "export" && csv_dir.empty()) return usage("export: --csv DIR is required");

  if (command == "init") {
    auto db = StudyDb::create(file, chamber);
    if (!db) return fail(db.error());
    std::cout << "created " << file << " for chamber '" << db->chamber() << "' (schema version " << db->schemaVersion()
              << ")\n";
    return 0;
  }
  auto db = StudyDb::open(file, chamber, Mode::kRead);
  if (!db) return fail(db.error());
  if (command == "plants") return listPlants(*db);
  if (command == "leaves") return listLeaves(*db);
  if (command == "jobs") return listJobs(*db);
  if (command == "series") return printSeries(*db, leaf);
  if (command == "table") return printTable(*db, scalar);
  leaf_probe::Status exported = db->exportCsv(csv_dir);
  if (!exported) return fail(exported.error());
  std::cout << "wrote plants, leaves, jobs, observations, plant_scans, attempts, measurements, scalars and spectra "
               ".csv to "
            << csv_dir << "\n";
  return 0;
}
