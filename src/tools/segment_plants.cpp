// segment_plants: plant separation (crop, then pots + stems + connectivity, or k-means; one box per plant) of a
// recorded chamber cloud (docs/perception.md). Prints JSON on stdout:
//   {"method", "plants": [{"id", "centroid": [x,y,z], "min": [x,y,z], "max": [x,y,z], "points"}],
//    "pots": [{"centre": [x,y], "radius", "rim_z", "stems", "stem_seen", "plant", "stem_centroids": [[x,y,z]]}],
//    "unassigned", "warnings": [...],
//    "timing_ms": {...}}
//   segment_plants --cloud FILE [--k N] [--method connectivity|kmeans] [--labels OUT.txt]
//                  [--crop xmin,ymin,zmin,xmax,ymax,zmax] [--config config/job.yaml]
// Exit status: 0 done, 1 the input cannot be separated (file, crop box, k, too few points, no pot and no k),
// 2 bad arguments.
#include <boost/program_options.hpp>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <vector>

#include "command_line.h"
#include "leaf_probe/common/json.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/stopwatch.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/cloud_io.h"
#include "leaf_probe/perception/plant_clustering.h"
#include "leaf_probe/perception/plant_separation.h"
#include "leaf_probe/probing/probe_job.h"

namespace po = boost::program_options;

namespace {

constexpr int kExitFailed = 1;
using leaf_probe::tools::kExitUsage;
constexpr char kName[] = "segment_plants";

using Clock = std::chrono::steady_clock;

/// "xmin,ymin,zmin,xmax,ymax,zmax" (commas or spaces) -> 6 finite numbers, or an empty vector.
std::vector<double> parseCrop(std::string text) {
  for (char& c : text) {
    if (c == ',') c = ' ';
  }
  std::istringstream in(text);
  std::vector<double> values;
  double v = 0.0;
  while (in >> v) values.push_back(v);
  if (!in.eof() || values.size() != 6) return {};
  for (double x : values) {
    if (!std::isfinite(x)) return {};
  }
  return values;
}

/// The plant separation's settings: the config's, with --method and --crop over them.
struct Settings {
  leaf_probe::PlantClusteringConfig config;
  leaf_probe::PlantSeparationConfig separation;
};

/// Loads the settings and checks the arguments against them; the exit status when they are refused.
std::optional<int> loadSettings(const po::variables_map& vm, const std::string& config_path,
                                const std::string& method_text, const std::string& crop_text, int k,
                                Settings& settings) {
  auto yaml = leaf_probe::loadYamlFile(config_path);
  if (!yaml) {
    std::cerr << kName << ": " << yaml.error() << "\n";
    return kExitUsage;
  }
  auto job = leaf_probe::loadProbeJobConfig(*yaml, config_path);
  if (!job) {
    std::cerr << kName << ": " << job.error() << "\n";
    return kExitUsage;
  }
  leaf_probe::PlantClusteringConfig& config = settings.config;
  leaf_probe::PlantSeparationConfig& separation = settings.separation;
  config = job->plants;
  separation = job->separation;
  if (vm.count("method")) {
    auto method = leaf_probe::plantSeparationMethodFromString(method_text);
    if (!method) {
      std::cerr << kName << ": --method: " << method.error() << "\n";
      return kExitUsage;
    }
    separation.method = *method;
  }
  if (vm.count("crop")) {
    const std::vector<double> crop = parseCrop(crop_text);
    if (crop.empty()) {
      std::cerr << kName << ": --crop '" << crop_text << "': expected six numbers xmin,ymin,zmin,xmax,ymax,zmax\n";
      return kExitUsage;
    }
    config.crop_min_m = Eigen::Vector3d(crop[0], crop[1], crop[2]);
    config.crop_max_m = Eigen::Vector3d(crop[3], crop[4], crop[5]);
    if ((config.crop_min_m.array() >= config.crop_max_m.array()).any()) {
      std::cerr << kName << ": --crop '" << crop_text << "': every minimum must be below its maximum\n";
      return kExitFailed;
    }
  }
  if (vm.count("k") && k < 1) {
    std::cerr << kName << ": --k " << k << ": the number of plants must be at least 1\n";
    return kExitFailed;
  }
  if (!vm.count("k") && separation.method == leaf_probe::PlantSeparationMethod::kKmeans) {
    std::cerr << kName << ": --method kmeans needs --k (the number of plants)\n";
    return kExitUsage;
  }
  return std::nullopt;
}

/// The cloud's points, in input order; `in_crop` counts the finite ones inside the crop box.
std::vector<Eigen::Vector3f> cloudPoints(const pcl::PointCloud<pcl::PointXYZ>& cloud,
                                         const leaf_probe::PlantClusteringConfig& config, size_t& in_crop) {
  std::vector<Eigen::Vector3f> points;
  points.reserve(cloud.size());
  const Eigen::Vector3f lo = config.crop_min_m.cast<float>(), hi = config.crop_max_m.cast<float>();
  for (const auto& p : cloud) {
    points.emplace_back(p.x, p.y, p.z);
    in_crop += points.back().allFinite() && (points.back().array() >= lo.array()).all() &&
               (points.back().array() <= hi.array()).all();
  }
  return points;
}

/// One plant id per input point, one a line; false (said on stderr) when the file cannot be written.
bool writeLabels(const std::string& labels_path, const std::vector<int>& labels) {
  std::ofstream out(labels_path);
  for (int label : labels) out << label << "\n";
  if (!out) {
    std::cerr << kName << ": cannot write " << labels_path << "\n";
    return false;
  }
  return true;
}

/// The JSON printed on stdout (see the top of this file).
leaf_probe::Json separationJson(const leaf_probe::PlantSeparation& result, double load_ms, double cluster_ms,
                                Clock::time_point start) {
  using leaf_probe::Json;
  Json json;
  json["method"] = leaf_probe::toString(result.method);
  json["plants"] = Json::array();
  for (const leaf_probe::PlantBox& b : result.plants) {
    json["plants"].push_back({{"id", b.id},
                              {"centroid", leaf_probe::jsonArray(b.centroid_m)},
                              {"min", leaf_probe::jsonArray(b.min_m)},
                              {"max", leaf_probe::jsonArray(b.max_m)},
                              {"points", b.points}});
  }
  json["pots"] = Json::array();
  for (const leaf_probe::PotInfo& pot : result.pots) {
    Json stems = Json::array();
    for (const Eigen::Vector3d& stem : pot.stems_m) stems.push_back(leaf_probe::jsonArray(stem));
    json["pots"].push_back({{"centre", {pot.centre_m.x(), pot.centre_m.y()}},
                            {"radius", pot.radius_m},
                            {"rim_z", pot.rim_z_m},
                            {"stems", pot.stems_m.size()},
                            {"stem_seen", pot.stem_seen},
                            {"plant", pot.plant},
                            {"stem_centroids", std::move(stems)}});
  }
  json["unassigned"] = result.unassigned_points;
  json["warnings"] = result.warnings;
  json["timing_ms"] = {{"load", load_ms}, {"clustering", cluster_ms}, {"total", leaf_probe::msSince(start)}};
  return json;
}

}  // namespace

int main(int argc, char** argv) {
  std::string cloud_path, crop_text, method_text, labels_path,
      config_path = leaf_probe::packageDir() + "/config/job.yaml";
  int k = 0;
  po::options_description options(
      "segment_plants: split a chamber cloud (base_link, metres) into plants (by pots and what joins each stem, or "
      "by k-means) and print one box per plant as JSON");
  options.add_options()("help,h", "show this help")("cloud", po::value(&cloud_path)->required(),
                                                    "input cloud: .pcd, .ply, or XYZ text (x y z per line, metres)")(
      "k", po::value(&k),
      "number of plants (>= 1); optional for connectivity (the pots found; a different count is reported), needed "
      "by k-means")("method", po::value(&method_text),
                    "connectivity or kmeans (default: the config's job.plant_separation.method)")(
      "labels", po::value(&labels_path),
      "write one plant id per input point, in input order, to this file (-1: outside the crop box or joined to no "
      "plant)")(
      "crop", po::value(&crop_text),
      "plant volume xmin,ymin,zmin,xmax,ymax,zmax in metres (default: the config's plant_separation crop box)")(
      "config", po::value(&config_path),
      "job YAML whose job.plant_separation section is used (default config/job.yaml)");
  po::variables_map vm;
  if (const std::optional<int> exit = leaf_probe::tools::parseCommandLine(argc, argv, kName, options, vm)) {
    return *exit;
  }
  const Clock::time_point start = Clock::now();
  Settings settings;
  if (auto failed = loadSettings(vm, config_path, method_text, crop_text, k, settings)) return *failed;
  const leaf_probe::PlantClusteringConfig& config = settings.config;

  auto cloud = leaf_probe::loadCloud(cloud_path);
  if (!cloud) {
    std::cerr << kName << ": " << cloud.error() << "\n";
    return kExitFailed;
  }
  const double load_ms = leaf_probe::msSince(start);
  size_t in_crop = 0;
  const std::vector<Eigen::Vector3f> points = cloudPoints(**cloud, config, in_crop);
  if (vm.count("k") && static_cast<size_t>(k) > in_crop) {
    std::cerr << kName << ": " << cloud_path << ": more plants (" << k << ") than points inside the crop box ("
              << in_crop << " of " << points.size() << ")\n";
    return kExitFailed;
  }
  const Clock::time_point cluster_start = Clock::now();
  leaf_probe::PlantSeparationRequest request;
  request.num_plants = k;
  auto result = leaf_probe::separatePlants(points, request, config, settings.separation);
  const double cluster_ms = leaf_probe::msSince(cluster_start);
  if (!result) {
    std::cerr << kName << ": " << cloud_path << ": " << result.error() << "\n";
    return kExitFailed;
  }
  for (const std::string& w : result->warnings) std::cerr << kName << ": warning: " << w << "\n";
  if (!labels_path.empty() && !writeLabels(labels_path, result->labels)) return kExitFailed;
  const leaf_probe::Json json = separationJson(*result, load_ms, cluster_ms, start);
  std::cout << leaf_probe::jsonText(json) << "\n";
  return 0;
}
