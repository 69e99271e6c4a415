// The main job against the simulated chamber (the embedded default): map, find plants, scan, segment leaves, probe
// every reachable segment, write the results folder and print the summary, scored against the scene's ground
// truth. The same ProbeJob runs on the real robot behind the ROS coordinator.
//   probe_job [--scene mockup_four_plants] [--out DIR] [--resume] [--probe raman_6mm] [--plants 4]
//             [--order paper|shortest] [--config-dir config] [--nodes N] [--no-report]
//             [--study FILE [--revisit]] [--day N]
#include <boost/program_options.hpp>

#include <chrono>
#include <ctime>
#include <iomanip>
#include <iostream>

#include "command_line.h"
#include "leaf_probe/sim/simulated_job.h"

namespace po = boost::program_options;
using namespace leaf_probe;

namespace {
// Exit statuses (README): 0 finished, 1 stopped by an error, 2 bad arguments, 3 a path touched the true scene,
// 4 finished but degraded (summary.json `warnings`).
constexpr int kExitContact = 3;
constexpr int kExitDegraded = 4;

std::string timestamp() {
  const std::time_t now = std::time(nullptr);
  char text[32];
  std::strftime(text, sizeof(text), "%Y%m%d-%H%M%S", std::localtime(&now));
  return text;
}
}  // namespace

int main(int argc, char** argv) {
  SimulatedJobOptions options;
  po::options_description desc(
      "probe_job: the full probing run against the simulated growth chamber, scored against ground truth");
  desc.add_options()("help,h", "show this help")("scene", po::value(&options.scene),
                                                 "scene name (config/scenes/NAME.yaml) or file")(
      "out", po::value(&options.out), "results folder (default results/<scene>-<time>)")(
      "resume", po::bool_switch(&options.resume), "continue a job in --out, keeping its rows")(
      "probe", po::value(&options.probe), "probe spec name from probes.yaml (default: job.yaml)")(
      "plants", po::value<int>(), "number of plants, >= 1 (default: job.yaml)")(
      "order", po::value(&options.order), "visit order: paper or shortest (default: job.yaml)")(
      "config-dir", po::value(&options.config_dir), "folder with robot, planner, perception, sim, probes, job YAML")(
      "calibration", po::value(&options.calibration_dir),
      "calibration files the pipeline believes (default config/calibration; 'cad': the URDF's CAD values)")(
      "nodes", po::value<int>(), "roadmap nodes (default: planner.yaml; a smaller roadmap builds faster)")(
      "no-report", "do not run scripts/report (report.html and figures) at the end")(
      "study", po::value(&options.study), "record the job in this study (SQLite; created when missing)")(
      "revisit", po::bool_switch(&options.revisit),
      "with --study: probe the leaves probed last time, at the same spot")(
      "strict", po::bool_switch(&options.strict),
      "a scan still degraded after its retries stops the job (arm home) instead of probing on")(
      "day", po::value<int>(),
      "the simulated world's day (plants that many days older, pots turned; default sim.yaml)");
  po::variables_map vm;
  if (const std::optional<int> exit = leaf_probe::tools::parseCommandLine(argc, argv, "probe_job", desc, vm)) {
    return *exit;
  }
  // Given values are checked, never silently replaced by defaults.
  if (vm.count("plants")) options.plants = vm["plants"].as<int>();
  if (vm.count("nodes")) options.roadmap_nodes = vm["nodes"].as<int>();
  if (vm.count("day")) {
    options.day = vm["day"].as<int>();
    if (*options.day < 0) {
      std::cerr << "probe_job: --day must be 0 or more\n";
      return 2;
    }
  }
  if (options.revisit && options.study.empty()) {
    std::cerr << "probe_job: --revisit needs --study FILE (the leaves of last time are in it)\n";
    return 2;
  }
  if (vm.count("probe") && options.probe.empty()) {
    std::cerr << "probe_job: --probe needs a probe name (see config/probes.yaml)\n";
    return 2;
  }
  if ((options.plants && *options.plants < 1) || (options.roadmap_nodes && *options.roadmap_nodes < 1)) {
    std::cerr << "probe_job: --plants and --nodes must be at least 1\n";
    return 2;
  }
  options.report = vm.count("no-report") == 0;
  if (options.out.empty()) options.out = "results/" + options.scene + "-" + timestamp();
  const auto started = std::chrono::steady_clock::now();
  options.progress = [&](const std::string& text) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    std::cerr << "[" << std::fixed << std::setprecision(1) << std::setw(6) << t << " s] " << text << "\n";
  };
  auto result = runSimulatedJob(options);
  if (!result) {
    std::cerr << "probe_job: " << result.error() << "\n";
    return 1;
  }
  std::cout << result->report << result->outliers;
  std::cout << "outcome table  one row per attempt in " << result->results_dir << "/summary.txt\n";
  if (!result->report_tables.empty()) {
    std::cout << "\n" << result->report_tables << "report in " << result->results_dir << "/report.html\n";
  }
  std::cout << "results in " << result->results_dir << "\n";
  // An executed path that touched the true scene is a failure of the run, whatever else went well; a job that lost
  // data or blocked space it could not see finished, degraded.
  if (result->audit.colliding_paths > 0) return kExitContact;
  return result->summary.warnings.empty() ? 0 : kExitDegraded;
}
