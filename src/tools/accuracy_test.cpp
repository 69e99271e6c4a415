// The paper's probing-accuracy test (Figure 13) against the simulated chamber: a 90 mm square face at 0, +-30,
// +-60 deg about base X and Y, scanned, its centroid probed perpendicularly, three repeats, scored against the
// world's truth. Writes accuracy.json, accuracy.txt and job.log into --out; prints the table next to the paper's.
//   accuracy_test --out DIR [--orientations x0,x+30,y-60] [--repeats N] [--sources] [--sources-repeats N]
//                 [--calibration DIR|cad] [--config-dir config] [--nodes N]
#include <boost/program_options.hpp>

#include <chrono>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "command_line.h"
#include "leaf_probe/sim/simulated_accuracy.h"

namespace po = boost::program_options;
using namespace leaf_probe;

int main(int argc, char** argv) {
  SimulatedAccuracyOptions options;
  std::string orientations, source_orientations;
  po::options_description desc("accuracy_test: the paper's probing-accuracy test against the simulated chamber");
  desc.add_options()("help,h", "show this help")("out", po::value(&options.out), "results folder (required, new)")(
      "orientations", po::value(&orientations), "comma-separated, e.g. x0,x+30,y-60 (default: accuracy.yaml)")(
      "repeats", po::value<int>(), "repeats per orientation (default: accuracy.yaml)")(
      "sources", po::bool_switch(&options.sources), "also the table of each error source alone")(
      "sources-repeats", po::value(&options.sources_repeats), "repeats per orientation in that table (default 1)")(
      "sources-orientations", po::value(&source_orientations), "orientations of that table (default: the test's)")(
      "calibration", po::value(&options.calibration_dir),
      "calibration files the pipeline believes (default config/calibration; 'cad': the URDF's CAD values)")(
      "placement", po::value(&options.placement),
      "sweep line placement: speed_profile (paper Eq. 1) or measured_poses (default: perception.yaml)")(
      "config-dir", po::value(&options.config_dir), "folder with the YAML files")(
      "nodes", po::value<int>(), "roadmap nodes (default: planner.yaml)");
  po::variables_map vm;
  if (const std::optional<int> exit = leaf_probe::tools::parseCommandLine(argc, argv, "accuracy_test", desc, vm)) {
    return *exit;
  }
  if (options.out.empty()) {
    std::cerr << "accuracy_test: --out DIR is required\n";
    return 2;
  }
  if (vm.count("repeats")) options.repeats = vm["repeats"].as<int>();
  if (vm.count("nodes")) options.roadmap_nodes = vm["nodes"].as<int>();
  if ((options.repeats && *options.repeats < 1) || (options.roadmap_nodes && *options.roadmap_nodes < 1) ||
      options.sources_repeats < 1) {
    std::cerr << "accuracy_test: --repeats, --sources-repeats and --nodes must be at least 1\n";
    return 2;
  }
  for (auto [text, into] : {std::make_pair(&orientations, &options.orientations),
                            std::make_pair(&source_orientations, &options.sources_orientations)}) {
    std::stringstream list(*text);
    for (std::string item; std::getline(list, item, ',');) {
      if (item.empty()) continue;
      auto o = parseOrientation(item);
      if (!o) {
        std::cerr << "accuracy_test: " << o.error() << "\n";
        return 2;
      }
      into->push_back(*o);
    }
  }
  const auto started = std::chrono::steady_clock::now();
  options.progress = [&](const std::string& text) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    std::cerr << "[" << std::fixed << std::setprecision(1) << std::setw(6) << t << " s] " << text << "\n";
  };
  auto result = runSimulatedAccuracy(options);
  if (!result) {
    std::cerr << "accuracy_test: " << result.error() << "\n";
    return 1;
  }
  std::cout << result->table;
  if (!result->sources_table.empty()) std::cout << "\n" << result->sources_table;
  std::cout << "results in " << options.out << " (accuracy.json, accuracy.txt, job.log)\n";
  return 0;
}
