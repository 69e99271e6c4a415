// track_leaves: leaf identity between two scans of one plant (docs/perception.md, "Leaf tracking").
//   track_leaves --before A --after B --out OUT.json [--config config/perception.yaml] [--auto]
//                [--pot-before x,y,z --pot-after x,y,z] [--verbose]
// Both clouds are segmented (LeafSegmenter, section leaf_segmentation), registered after -> before and matched.
// OUT.json: {"leaves": [{"id", "status", "before": [x,y,z] or null, "after": [x,y,z] or null}], "registration":
// {...}, "timing_ms": {...}}; each position is an input point on that leaf in that day's cloud.
#include <boost/program_options.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <optional>
#include <sstream>

#include "command_line.h"
#include "leaf_probe/common/json.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/cloud_io.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/perception/leaf_tracking.h"

namespace po = boost::program_options;

namespace leaf_probe {
namespace {

struct Day {
  std::string path;
  std::vector<Eigen::Vector3f> input;  // the cloud as read, for the reported points
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud;
  LeafSegmentation segmentation;
};

std::optional<PotAnchor> parsePot(const std::string& text, std::string& error) {
  if (text.empty()) return std::nullopt;
  std::stringstream in(text);
  PotAnchor pot;
  char comma = 0;
  in >> pot.centre_m.x() >> comma >> pot.centre_m.y() >> comma >> pot.centre_m.z();
  if (!in || !pot.centre_m.allFinite()) error = "expected x,y,z in metres, got '" + text + "'";
  return pot;
}

/// The input point nearest `p` (the tracker reports points of the voxelised cloud; the tool reports input points).
Eigen::Vector3f nearestInput(const std::vector<Eigen::Vector3f>& input, const Eigen::Vector3d& p) {
  const Eigen::Vector3f q = p.cast<float>();
  size_t best = 0;
  float best_d = std::numeric_limits<float>::max();
  for (size_t i = 0; i < input.size(); ++i) {
    const float d = (input[i] - q).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return input[best];
}

/// The input point nearest `p` at micrometres (the input's own precision as text), or null.
Json point(const std::vector<Eigen::Vector3f>& input, const std::optional<Eigen::Vector3d>& p) {
  if (!p) return nullptr;
  const Eigen::Vector3f q = nearestInput(input, *p);
  auto micrometres = [](float v) { return std::round(static_cast<double>(v) * 1e6) / 1e6; };
  return Json::array({micrometres(q.x()), micrometres(q.y()), micrometres(q.z())});
}

/// Reads a day's cloud; false (said on stderr) when it cannot be read or is not in metres.
bool loadDay(Day& day, const LeafTrackingConfig& tracking) {
  auto cloud = loadCloud(day.path);
  if (!cloud) {
    std::cerr << "track_leaves: " << cloud.error() << "\n";
    return false;
  }
  for (const auto& p : **cloud) day.input.emplace_back(p.x, p.y, p.z);
  // Scale first: a cloud in millimetres gets this message, not the segmenter's.
  if (auto s = checkPlantCloudMetres(day.input, tracking); !s) {
    std::cerr << "track_leaves: " << day.path << ": " << s.error() << "\n";
    return false;
  }
  day.cloud = *cloud;
  return true;
}

/// Segments a day's cloud; false (said on stderr) when it fails or finds no leaf. Warnings go to stderr.
bool segmentDay(Day& day, const LeafSegmenter& segmenter) {
  auto segmentation = segmenter.segment(*day.cloud);
  if (!segmentation) {
    std::cerr << "track_leaves: " << day.path << ": " << segmentation.error() << "\n";
    return false;
  }
  if (segmentation->segments.empty()) {
    std::cerr << "track_leaves: " << day.path << ": no leaves found"
              << (segmentation->empty_reason.empty() ? "" : " (" + segmentation->empty_reason + ")") << "\n";
    return false;
  }
  for (const auto& w : segmentation->warnings) std::cerr << "track_leaves: " << day.path << ": warning: " << w << "\n";
  day.segmentation = std::move(*segmentation);
  return true;
}

/// OUT.json: the leaves, the registration and the timing.
Json trackingJson(const Day (&days)[2], const LeafMatching& matching, double segment_ms) {
  // One entry per leaf identity: pairs (by before segment), then leaves missing after, then new ones.
  Json json;
  json["leaves"] = Json::array();
  int id = 0;
  auto entry = [&](const char* status, const std::optional<Eigen::Vector3d>& before,
                   const std::optional<Eigen::Vector3d>& after) {
    json["leaves"].push_back({{"id", id},
                              {"status", status},
                              {"before", point(days[0].input, before)},
                              {"after", point(days[1].input, after)}});
    ++id;
  };
  for (const auto& p : matching.pairs) entry("matched", p.before_point, p.after_point);
  for (const auto& m : matching.missing_leaves) entry("missing", m.point, std::nullopt);
  for (const auto& n : matching.new_leaves) entry("new", std::nullopt, n.point);
  const PlantRegistration& r = matching.registration;
  const Eigen::Matrix4d T = r.T_before_after.matrix();
  Json rows = Json::array();
  for (int i = 0; i < 4; ++i) rows.push_back({T(i, 0), T(i, 1), T(i, 2), T(i, 3)});
  json["registration"] = {{"turn_deg", r.turn_deg},
                          {"fitness_rms_m", r.fitness_rms_m},
                          {"inlier_fraction", r.inlier_fraction},
                          {"accepted", r.accepted},
                          {"T_before_after", rows}};
  json["timing_ms"] = {{"segmentation", segment_ms},
                       {"registration", matching.timings.registration_ms},
                       {"matching", matching.timings.matching_ms}};
  return json;
}

/// --verbose: the registration, each pair's cost terms and the time taken.
void printDetails(const LeafMatching& matching, double segment_ms) {
  const PlantRegistration& r = matching.registration;
  const Eigen::Matrix4d T = r.T_before_after.matrix();
  std::printf("registration: turn %.2f deg, shift [%.4f %.4f %.4f] m, fit %.2f mm, inliers %.0f %%, %d iterations\n",
              r.turn_deg, T(0, 3), T(1, 3), T(2, 3), r.fitness_rms_m * 1e3, r.inlier_fraction * 100.0, r.iterations);
  for (const auto& p : matching.pairs) {
    std::printf(
        "  segment %u -> %u: cost %.2f (overlap %.2f, centroid %.1f mm, normal %.1f deg, area x%.2f, stem "
        "junction %.1f mm)\n",
        p.before_id, p.after_id, p.cost, p.overlap, p.centroid_distance_m * 1e3, p.normal_angle_deg, p.area_ratio,
        p.base_distance_m * 1e3);
  }
  std::printf("time: segmentation %.0f ms (both clouds), matching %.0f ms (registration %.0f)\n", segment_ms,
              matching.timings.total_ms, matching.timings.registration_ms);
}

}  // namespace

int trackLeaves(int argc, char** argv) {
  std::string before_path, after_path, out_path, config_path = packageDir() + "/config/perception.yaml";
  std::string pot_before_text, pot_after_text;
  po::options_description options("track_leaves: the same leaves in two scans of one plant (clouds in metres)");
  options.add_options()("help,h", "show this help")("before", po::value(&before_path)->required(),
                                                    "earlier cloud: .pcd, .ply, or XYZ text (metres)")(
      "after", po::value(&after_path)->required(), "later cloud of the same plant")(
      "out", po::value(&out_path)->required(), "output JSON file")("config", po::value(&config_path),
                                                                   "perception YAML (section leaf_segmentation)")(
      "auto", "derive the segmenter's resolution parameters from each cloud's spacing and noise")(
      "pot-before", po::value(&pot_before_text), "pot rim centre x,y,z in the before cloud (anchor; optional)")(
      "pot-after", po::value(&pot_after_text), "pot rim centre x,y,z in the after cloud")(
      "verbose,v", "print the registration, each pair's cost terms and the time taken");
  po::variables_map vm;
  if (const std::optional<int> exit = leaf_probe::tools::parseCommandLine(argc, argv, "track_leaves", options, vm)) {
    return *exit;
  }
  const bool verbose = vm.count("verbose") > 0;
  std::string pot_error;
  const std::optional<PotAnchor> pot_before = parsePot(pot_before_text, pot_error);
  const std::optional<PotAnchor> pot_after = parsePot(pot_after_text, pot_error);
  if (!pot_error.empty() || pot_before.has_value() != pot_after.has_value()) {
    std::cerr << "track_leaves: --pot-before / --pot-after: "
              << (pot_error.empty() ? "give both or neither" : pot_error) << "\n";
    return 2;
  }
  auto yaml = loadYamlFile(config_path);
  if (!yaml) {
    std::cerr << "track_leaves: " << yaml.error() << "\n";
    return 2;
  }
  auto config = loadLeafSegmenterConfig((*yaml)["leaf_segmentation"], config_path);
  if (!config) {
    std::cerr << "track_leaves: " << config.error() << "\n";
    return 2;
  }
  if (vm.count("auto")) config->auto_resolution = true;
  const LeafTrackingConfig tracking;
  const LeafSegmenter segmenter(*config);

  const auto t0 = std::chrono::steady_clock::now();
  Day days[2];
  days[0].path = before_path;
  days[1].path = after_path;
  for (Day& day : days) {
    if (!loadDay(day, tracking)) return 1;
  }
  for (Day& day : days) {
    if (!segmentDay(day, segmenter)) return 1;
  }
  const auto t1 = std::chrono::steady_clock::now();
  auto matching = matchLeaves(plantLeavesFromSegmentation(days[0].segmentation, pot_before),
                              plantLeavesFromSegmentation(days[1].segmentation, pot_after), tracking);
  if (!matching) {
    std::cerr << "track_leaves: " << matching.error() << "\n";
    return 1;
  }
  const double segment_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();

  const Json json = trackingJson(days, *matching, segment_ms);
  const PlantRegistration& r = matching->registration;
  std::ofstream out(out_path);
  out << jsonText(json) << "\n";
  if (!out) {
    std::cerr << "track_leaves: cannot write " << out_path << "\n";
    return 1;
  }
  // A refused registration pairs nothing: every leaf is listed as new or missing, and the user is told why.
  if (!r.accepted) std::cerr << "track_leaves: warning: " << r.refusal << "\n";
  if (verbose) printDetails(*matching, segment_ms);
  std::printf("%zu + %zu segments: %zu matched, %zu new, %zu missing -> %s\n", days[0].segmentation.segments.size(),
              days[1].segmentation.segments.size(), matching->pairs.size(), matching->new_leaves.size(),
              matching->missing_leaves.size(), out_path.c_str());
  return 0;
}

}  // namespace leaf_probe

int main(int argc, char** argv) { return leaf_probe::trackLeaves(argc, argv); }
