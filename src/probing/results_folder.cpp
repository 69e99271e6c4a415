#include "leaf_probe/probing/results_folder.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>

namespace leaf_probe {

namespace fs = std::filesystem;

namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> fields(1);
  for (char c : line) {
    if (c == ',') {
      fields.emplace_back();
    } else if (c != '\r') {
      fields.back() += c;
    }
  }
  return fields;
}

/// x y z (float) and, when asked and present, an int32 field `label_field`, of a PCD file.
Status readPcd(const std::string& path, std::vector<Eigen::Vector3f>& points, std::vector<int>* labels,
               const std::string& label_field = "") {
  pcl::PCLPointCloud2 cloud;
  pcl::PCDReader reader;
  // PCL prints its own complaint to stderr; the warning here names the file.
  if (reader.read(path, cloud) != 0) return Error{path + ": not a readable PCD file (truncated?)"};
  const size_t n = static_cast<size_t>(cloud.width) * cloud.height;
  if (cloud.point_step == 0 || cloud.data.size() < n * cloud.point_step) return Error{path + ": data cut short"};
  int offset[3] = {-1, -1, -1};
  int label_offset = -1;
  for (const auto& f : cloud.fields) {
    const bool is_float = f.datatype == pcl::PCLPointField::FLOAT32;
    if (is_float && f.name == "x") offset[0] = static_cast<int>(f.offset);
    if (is_float && f.name == "y") offset[1] = static_cast<int>(f.offset);
    if (is_float && f.name == "z") offset[2] = static_cast<int>(f.offset);
    if (!label_field.empty() && f.name == label_field && f.datatype == pcl::PCLPointField::INT32) {
      label_offset = static_cast<int>(f.offset);
    }
  }
  if (offset[0] < 0 || offset[1] < 0 || offset[2] < 0) return Error{path + ": no float x y z fields"};
  if (labels && label_offset < 0) return Error{path + ": no int32 field '" + label_field + "'"};
  points.clear();
  points.reserve(n);
  if (labels) labels->clear();
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* p = cloud.data.data() + i * cloud.point_step;
    float xyz[3];
    for (int k = 0; k < 3; ++k) std::memcpy(&xyz[k], p + offset[k], sizeof(float));
    points.emplace_back(xyz[0], xyz[1], xyz[2]);
    if (labels) {
      int32_t label = 0;
      std::memcpy(&label, p + label_offset, sizeof(label));
      labels->push_back(label);
    }
  }
  return Status::Ok();
}

void readCandidates(const std::string& path, std::map<int, ResultsFolderPlant>& plants,
                    std::vector<std::string>& warnings) {
  std::ifstream in(path);
  if (!in) {
    warnings.push_back(path + ": missing (no candidates shown)");
    return;
  }
  std::string line;
  if (!std::getline(in, line)) {
    warnings.push_back(path + ": empty");
    return;
  }
  const std::vector<std::string> header = split(line);
  std::map<std::string, size_t> column;
  for (size_t i = 0; i < header.size(); ++i) column[header[i]] = i;
  for (const char* name : {"plant", "segment", "x_m", "y_m", "z_m", "normal_x", "normal_y", "normal_z"}) {
    if (!column.count(name)) {
      warnings.push_back(path + ": no column '" + name + "' (no candidates shown)");
      return;
    }
  }
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty()) continue;
    const std::vector<std::string> f = split(line);
    const std::string where = path + ":" + std::to_string(line_number) + ": ";
    if (f.size() != header.size()) {
      warnings.push_back(where + "expected " + std::to_string(header.size()) + " columns, found " +
                         std::to_string(f.size()) + " (row skipped)");
      continue;
    }
    try {
      const auto num = [&](const char* name) { return std::stod(f[column.at(name)]); };
      ProbeTarget c;
      const int plant = std::stoi(f[column.at("plant")]);
      c.segment = static_cast<uint32_t>(std::stoul(f[column.at("segment")]));
      c.position = {num("x_m"), num("y_m"), num("z_m")};
      c.normal = {num("normal_x"), num("normal_y"), num("normal_z")};
      if (column.count("rms_m")) c.rms_m = num("rms_m");
      if (!c.position.allFinite() || !c.normal.allFinite()) throw std::invalid_argument("not finite");
      ResultsFolderPlant& p = plants[plant];
      p.id = plant;
      p.candidates.push_back(c);
    } catch (const std::exception&) {
      warnings.push_back(where + "malformed number (row skipped)");
    }
  }
}

PlantBox boxOf(int id, const std::vector<Eigen::Vector3f>& points) {
  PlantBox b;
  b.id = id;
  b.min_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  b.max_m = -b.min_m;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : points) {
    const Eigen::Vector3d q = p.cast<double>();
    b.min_m = b.min_m.cwiseMin(q);
    b.max_m = b.max_m.cwiseMax(q);
    sum += q;
  }
  b.centroid_m = sum / static_cast<double>(points.size());
  b.points = static_cast<int>(points.size());
  return b;
}

}  // namespace

std::vector<PlantBox> ResultsFolder::plantBoxes() const {
  std::vector<PlantBox> boxes;
  for (const auto& [id, plant] : plants) {
    const std::vector<Eigen::Vector3f>& points = plant.scan.empty() ? plant.points : plant.scan;
    if (!points.empty()) boxes.push_back(boxOf(id, points));
  }
  return boxes;
}

std::vector<ProbeAttempt> readAttemptsLenient(const std::string& path, std::vector<std::string>& warnings) {
  std::ifstream in(path);
  if (!in) {
    warnings.push_back(path + ": missing (no attempts shown)");
    return {};
  }
  std::string header;
  std::getline(in, header);
  std::vector<std::string> rows;
  for (std::string line; std::getline(in, line);) rows.push_back(line);
  size_t data_rows = 0;
  for (const std::string& r : rows) data_rows += r.empty() ? 0 : 1;
  if (!ResultsLog::isAttemptsHeader(header)) {
    warnings.push_back(path + ": not a probe attempts file (header differs) (no attempts shown)");
    return {};
  }
  // The whole file through the log's own reader first (the usual case: every row good).
  auto all = ResultsLog::readCsv(path);
  if (all && all->size() == data_rows) return *all;
  // Else row by row, each on its own through the same reader, so that one bad row costs only itself.
  static int counter = 0;
  const fs::path scratch = fs::temp_directory_path() /
                           ("leaf_probe_row_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + ".csv");
  std::vector<ProbeAttempt> attempts;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].empty()) continue;
    const std::string where = path + ":" + std::to_string(i + 2) + ": ";
    {
      std::ofstream out(scratch, std::ios::trunc);
      out << header << '\n' << rows[i] << '\n';
    }
    auto one = ResultsLog::readCsv(scratch.string());
    if (!one) {
      const std::string error = one.error();
      const size_t colon = error.find(": ", error.find(scratch.filename().string()) + 1);
      warnings.push_back(where + (colon == std::string::npos ? error : error.substr(colon + 2)) + " (row skipped)");
    } else if (one->empty()) {
      warnings.push_back(where + "row cut short (skipped)");
    } else {
      attempts.push_back(one->front());
    }
  }
  std::error_code ec;
  fs::remove(scratch, ec);
  return attempts;
}

Result<ResultsFolder> readResultsFolder(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Error{dir + ": not a results folder (no such directory)"};
  ResultsFolder folder;
  folder.dir = dir;
  const fs::path root(dir);
  if (const std::string map = (root / "chamber_map.pcd").string(); fs::exists(map)) {
    if (auto status = readPcd(map, folder.chamber_map, nullptr); !status) folder.warnings.push_back(status.error());
  } else {
    folder.warnings.push_back(map + ": missing (no chamber map shown)");
  }
  // plant_<id>_scan.pcd and plant_<id>_segments.pcd, in id order.
  const std::regex name(R"(plant_(-?\d+)_(scan|segments)\.pcd)");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(root, ec)) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& file : files) {
    std::smatch m;
    const std::string base = file.filename().string();
    if (!std::regex_match(base, m, name)) continue;
    const int id = std::stoi(m[1]);
    ResultsFolderPlant& plant = folder.plants[id];
    plant.id = id;
    if (m[2] == "scan") {
      if (auto status = readPcd(file.string(), plant.scan, nullptr); !status) {
        folder.warnings.push_back(status.error());
      }
    } else {
      if (auto status = readPcd(file.string(), plant.points, &plant.labels, "segment"); !status) {
        folder.warnings.push_back(status.error());
        plant.points.clear();
        plant.labels.clear();
      }
    }
  }
  if (folder.plants.empty()) folder.warnings.push_back(dir + ": no plant_<id>_scan.pcd or plant_<id>_segments.pcd");
  for (const auto& [id, plant] : folder.plants) {
    const std::string segments = (root / ("plant_" + std::to_string(id) + "_segments.pcd")).string();
    if (!fs::exists(segments)) folder.warnings.push_back(segments + ": missing (no segments shown for this plant)");
  }
  readCandidates((root / "candidates.csv").string(), folder.plants, folder.warnings);
  folder.attempts = readAttemptsLenient((root / "probe_attempts.csv").string(), folder.warnings);
  return folder;
}

}  // namespace leaf_probe
