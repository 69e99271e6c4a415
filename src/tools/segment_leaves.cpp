// segment_leaves: leaf segmentation and probing candidates of one plant cloud (docs/perception.md).
//   segment_leaves --cloud plant.pcd --out result.json [--config config/perception.yaml] [--image top.png]
//                  [--auto] [--preset coarse] [--probe raman_6mm [--probes config/probes.yaml]]
#include <boost/program_options.hpp>
#include <fstream>
#include <iostream>

#include "command_line.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/perception/cloud_io.h"
#include "leaf_probe/perception/leaf_segmenter.h"

namespace po = boost::program_options;

int main(int argc, char** argv) {
  std::string cloud_path, out_path, config_path = leaf_probe::packageDir() + "/config/perception.yaml";
  std::string image_path, preset_name, probe_name, probes_path = leaf_probe::packageDir() + "/config/probes.yaml";
  double pixel_m = 0.0005;
  po::options_description options("segment_leaves: leaf segments and probing candidates of a plant cloud (metres)");
  options.add_options()("help,h", "show this help")("cloud", po::value(&cloud_path)->required(),
                                                    "input cloud: .pcd, .ply, or XYZ text (x y z per line, metres)")(
      "out", po::value(&out_path)->required(), "output JSON file")("config", po::value(&config_path),
                                                                   "perception YAML (section leaf_segmentation)")(
      "image", po::value(&image_path), "optional top-view PNG (segments coloured, rejected red, candidates white)")(
      "pixel-m", po::value(&pixel_m), "top-view pixel size in metres (default 0.0005)")(
      "auto", "derive voxel size, neighbours, supervoxel sizes and the RMS limit from the cloud's spacing and noise")(
      "preset", po::value(&preset_name),
      "parameter preset of the config's leaf_segmentation.presets (coarse: photogrammetry, phone and depth-camera "
      "scans)")("probe", po::value(&probe_name),
                "probe name in the probes file: its footprint_diameter_m sets the patch size")(
      "probes", po::value(&probes_path), "probe specifications (default config/probes.yaml)");
  po::variables_map vm;
  if (const std::optional<int> exit = leaf_probe::tools::parseCommandLine(argc, argv, "segment_leaves", options, vm)) {
    return *exit;
  }
  auto yaml = leaf_probe::loadYamlFile(config_path);
  if (!yaml) {
    std::cerr << "segment_leaves: " << yaml.error() << "\n";
    return 2;
  }
  auto config = leaf_probe::loadLeafSegmenterConfig((*yaml)["leaf_segmentation"], config_path);
  if (!config) {
    std::cerr << "segment_leaves: " << config.error() << "\n";
    return 2;
  }
  if (vm.count("auto")) config->auto_resolution = true;
  if (!preset_name.empty()) {
    auto preset = leaf_probe::applyLeafSegmenterPreset(*config, preset_name);
    if (!preset) {
      std::cerr << "segment_leaves: " << preset.error() << "\n";
      return 2;
    }
    config = std::move(preset);
  }
  if (!probe_name.empty()) {
    // Only the footprint is needed here; the probing library validates the whole file (shipped_config_test).
    auto probes = leaf_probe::loadYamlFile(probes_path);
    if (!probes) {
      std::cerr << "segment_leaves: " << probes.error() << "\n";
      return 2;
    }
    const YAML::Node footprint = (*probes)["probes"][probe_name]["footprint_diameter_m"];
    if (!footprint || !footprint.IsScalar()) {
      std::cerr << "segment_leaves: " << probes_path << ": no probes." << probe_name << ".footprint_diameter_m\n";
      return 2;
    }
    try {
      config->probe_footprint_m = footprint.as<double>();
    } catch (const YAML::Exception&) {
      std::cerr << "segment_leaves: " << probes_path << ": probes." << probe_name
                << ".footprint_diameter_m is not a number\n";
      return 2;
    }
  }
  auto cloud = leaf_probe::loadCloud(cloud_path);
  if (!cloud) {
    std::cerr << "segment_leaves: " << cloud.error() << "\n";
    return 1;
  }
  auto result = leaf_probe::LeafSegmenter(*config).segment(**cloud);
  if (!result) {
    std::cerr << "segment_leaves: " << cloud_path << ": " << result.error() << "\n";
    return 1;
  }
  std::ofstream out(out_path);
  out << leaf_probe::toJson(*result);
  if (!out) {
    std::cerr << "segment_leaves: cannot write " << out_path << "\n";
    return 1;
  }
  for (const auto& w : result->warnings) std::cerr << "segment_leaves: warning: " << w << "\n";
  if (!result->empty_reason.empty()) std::cerr << "segment_leaves: " << result->empty_reason << "\n";
  if (!image_path.empty()) {
    if (auto status = leaf_probe::writeTopViewPng(*result, image_path, pixel_m); !status) {
      std::cerr << "segment_leaves: " << status.error() << "\n";
      return 1;
    }
  }
  std::cout << (*cloud)->size() << " points -> " << result->cloud->size() << " voxels, " << result->segments.size()
            << " segments, " << result->candidates.size() << " candidates in " << result->timings.total_ms << " ms"
            << " (spacing " << result->figures.spacing_m << " m, noise " << result->figures.noise_m << " m, voxel "
            << result->parameters.voxel_size_m << " m, RMS limit " << result->parameters.max_plane_rms_m << " m) -> "
            << out_path << "\n";
  return 0;
}
