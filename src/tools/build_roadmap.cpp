// Builds the PRMCE roadmap offline and writes the versioned roadmap file.
//   build_roadmap --config config/planner.yaml --robot config/robot.yaml [--nodes 5000 --neighbours 20 --seed 1]
//                 [--threads 2] [--out FILE]
#include <boost/program_options.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "command_line.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/planning/planner_config.h"
#include "leaf_probe/planning/roadmap.h"
#include "leaf_probe/probing/job_setup.h"

namespace po = boost::program_options;
using namespace leaf_probe;

int main(int argc, char** argv) {
  po::options_description desc("build_roadmap: offline PRMCE roadmap build");
  std::string config_file = packageDir() + "/config/planner.yaml";
  std::string robot_file = packageDir() + "/config/robot.yaml";
  std::string out;
  std::string calibration;
  int nodes = -1, neighbours = -1, threads = -1;
  int64_t seed = -1;
  desc.add_options()("help,h", "show this help")("config", po::value(&config_file), "planner YAML")(
      "robot", po::value(&robot_file), "robot YAML (URDF, sampling ranges)")(
      "calibration", po::value(&calibration),
      "calibration folder whose mounts and tip the arm's boxes carry, as the job's (default: calibration/ beside "
      "the robot YAML; cad = the URDF's values)")("nodes", po::value(&nodes), "N")(
      "neighbours", po::value(&neighbours), "K")("seed", po::value(&seed), "random seed")(
      "threads", po::value(&threads), "worker threads")("out", po::value(&out), "output file (default: config)");
  po::variables_map vm;
  if (const std::optional<int> exit = leaf_probe::tools::parseCommandLine(argc, argv, "build_roadmap", desc, vm)) {
    return *exit;
  }
  Result<PlannerConfig> config = loadPlannerConfigFile(config_file);
  if (!config) {
    std::cerr << "build_roadmap: " << config.error() << "\n";
    return 1;
  }
  if (calibration.empty()) calibration = (std::filesystem::path(robot_file).parent_path() / "calibration").string();
  RobotConfig robot;
  auto arm = pipelineArmModel(robot_file, calibration, &robot);  // the job's robot (probing/job_setup.h)
  if (!arm) {
    std::cerr << "build_roadmap: " << arm.error() << "\n";
    return 1;
  }
  RoadmapBuildConfig build = config->roadmap;
  build.sample_lower_rad = robot.sampling.lower;
  build.sample_upper_rad = robot.sampling.upper;
  if (nodes >= 0) build.nodes = nodes;
  if (neighbours >= 0) build.neighbours = neighbours;
  if (seed >= 0) build.seed = static_cast<uint64_t>(seed);
  if (threads >= 0) build.threads = threads;
  if (out.empty()) out = config->roadmap_file;

  std::cerr << "build_roadmap: N=" << build.nodes << " K=" << build.neighbours << " seed=" << build.seed
            << " threads=" << build.threads << " cell=" << build.grid.cell_size_m << " m\n";
  Result<Roadmap> rm = buildRoadmap(**arm, build, stderrProgressBar());
  if (!rm) {
    std::cerr << "build_roadmap: " << rm.error() << "\n";
    return 1;
  }
  std::error_code ec;
  const std::filesystem::path parent = std::filesystem::path(out).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  if (Status s = saveRoadmap(*rm, out); !s) {
    std::cerr << "build_roadmap: " << s.error() << "\n";
    return 1;
  }
  const auto bytes = std::filesystem::file_size(out, ec);
  std::printf(
      "nodes %zu  edges %zu (of %llu candidates, %llu self-colliding)  cell entries %zu (%.0f per edge)\n"
      "sample attempts %llu  build %.2f s  file %s (%.1f MB)\n",
      rm->nodes.size(), rm->edges.size(), static_cast<unsigned long long>(rm->stats.candidate_edges),
      static_cast<unsigned long long>(rm->stats.self_colliding_edges), static_cast<size_t>(rm->numEntries()),
      rm->edges.empty() ? 0.0 : static_cast<double>(rm->numEntries()) / static_cast<double>(rm->edges.size()),
      static_cast<unsigned long long>(rm->stats.sample_attempts), rm->stats.build_s, out.c_str(),
      static_cast<double>(bytes) / 1e6);
  return 0;
}
