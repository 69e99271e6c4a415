// calibrate_sim: runs the three guided calibration routines against the simulated world (config/sim.yaml's
// `world` section is the truth), solves each session as the calibrate_* tools do, writes the calibration files,
// compares them with the world truth and writes calibration_report.json:
//   {"tcp": {"error_mm"}, "handeye": {"error_mm", "error_deg"},
//    "profilometer": {"error_mm", "error_deg", "iterations", "rms_mm"}}
//   calibrate_sim --out results/calibration        (scripts/calibrate --sim --out DIR)
// DIR gets sessions/{tcp,handeye,profilometer}/, tcp.yaml, kinect_handeye.yaml, profilometer.yaml,
// profilometer_convergence.{txt,png}, calibration_report.json.
#include <boost/program_options.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "leaf_probe/calibration/calibration_session.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/sim/calibration_routines.h"

namespace po = boost::program_options;
using namespace leaf_probe;

namespace {

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int fail(const std::string& message) {
  std::cerr << "calibrate_sim: " << message << "\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  po::options_description options("calibrate_sim: all three calibration routines against the simulated world");
  std::string out, config_dir = packageDir() + "/config";
  unsigned seed = 0;
  options.add_options()("help,h", "this help")("out", po::value(&out), "output folder")(
      "config", po::value(&config_dir)->default_value(config_dir), "config folder (robot.yaml, sim.yaml)")(
      "seed", po::value(&seed)->default_value(0),
      "0: the shipped seeds; else reseeds the routines and the world's noise");
  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, options), vm);
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "calibrate_sim: " << e.what() << "\n" << options;
    return 2;
  }
  if (vm.count("help")) {
    std::cout << options;
    return 0;
  }
  if (out.empty()) {
    std::cerr << "calibrate_sim: --out is required\n" << options;
    return 2;
  }

  auto robot = loadRobotConfigFile(config_dir + "/robot.yaml");
  if (!robot) return fail(robot.error());
  auto cad = sensingUnitFromUrdf(readFile(robot->urdf_path));
  if (!cad) return fail(robot->urdf_path + ": " + cad.error());
  auto sim = loadYamlFile(config_dir + "/sim.yaml");
  if (!sim) return fail(sim.error());
  CalibrationRoutineSetup setup;
  auto world = loadWorldConfig((*sim)["world"], config_dir + "/sim.yaml");
  if (!world) return fail(world.error());
  auto kinect = loadKinectConfig((*sim)["kinect"], config_dir + "/sim.yaml");
  if (!kinect) return fail(kinect.error());
  auto profilometer = loadProfilometerConfig((*sim)["profilometer"], config_dir + "/sim.yaml");
  if (!profilometer) return fail(profilometer.error());
  setup.world = *world;
  setup.cad = *cad;
  setup.kinect = *kinect;
  setup.profilometer = *profilometer;
  setup.start = robot->home_rad;
  setup.limits = robot->limits;
  setup.progress = [](const std::string& s) { std::printf("%s\n", s.c_str()); };
  CalibrationRoutineConfig routine;
  if (seed != 0) {
    routine.seed = seed;
    setup.world.seed = seed + 1000;
  }

  auto report = runSimulatedCalibration(setup, routine, out);
  if (!report) return fail(report.error());
  std::printf("%s", report->table.c_str());
  std::printf("wrote %s/calibration_report.json and the calibration files\n", out.c_str());
  return 0;
}
