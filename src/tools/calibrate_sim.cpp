// calibrate_sim: runs the three guided calibration routines against the simulated world (config/sim.yaml's
// `world` section is the truth), solves each session as the calibrate_* tools do, writes the calibration files,
// compares them with the world truth and writes calibration_report.json:
//   {"tcp": {"error_mm"}, "handeye": {"error_mm", "error_deg"},
//    "profilometer": {"error_mm", "error_deg", "iterations", "rms_mm"}}
//   calibrate_sim --out results/calibration        (scripts/calibrate --sim --out DIR)
// DIR gets sessions/{tcp,handeye,profilometer}/, tcp.yaml, kinect_handeye.yaml, profilometer.yaml,
// profilometer_convergence.{txt,png}, calibration_report.json. Every pose and move is collision-checked (the arm and
// the chamber parts of robot.yaml, the routine's calibration object).
//   calibrate_sim --guided --out DIR [--routine-config FILE] [--scene empty_chamber]
// runs the driver-mode routines instead (calibration/guided_routine.h: the fixture and pose generators of
// config/calibration_routine.yaml, the TCP from taught poses) through an in-process rig (sim/chamber_rig.h) against
// the same world: what sim_calibrate.launch does through ur_driver, in a few seconds, with the same report.
//   calibrate_sim --teach-tcp FILE [--poses 8]    writes taught TCP joints for the guided routine through ur_driver
// in simulation (sim_calibrate.launch tcp_taught_file:=FILE): the TRUE tip on config/calibration_routine.yaml's
// tcp_point_m, as the fake controller reports the joints.
#include <boost/program_options.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "command_line.h"
#include "leaf_probe/calibration/calibration_session.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/planning/collision_model_arm.h"
#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/sim/calibration_routines.h"
#include "leaf_probe/sim/chamber_rig.h"
#include "leaf_probe/sim/scene.h"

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
  std::string out, config_dir = packageDir() + "/config", teach, routine_config, scene_name = "empty_chamber";
  bool guided = false;
  unsigned seed = 0;
  int poses = 8;
  options.add_options()("help,h", "this help")("out", po::value(&out), "output folder")(
      "config", po::value(&config_dir)->default_value(config_dir), "config folder (robot.yaml, sim.yaml)")(
      "seed", po::value(&seed)->default_value(0),
      "0: the shipped seeds; else reseeds the routines and the world's noise")(
      "teach-tcp", po::value(&teach), "write taught TCP joints (calibration_routine ~tcp_taught_file) and exit")(
      "poses", po::value(&poses)->default_value(8), "with --teach-tcp: how many")(
      "guided", po::bool_switch(&guided),
      "the driver-mode routines (the fixture of --routine-config) through an in-process rig")(
      "routine-config", po::value(&routine_config),
      "calibration_routine.yaml (default: CONFIG/calibration_routine.yaml)")(
      "scene", po::value(&scene_name)->default_value(scene_name),
      "with --guided: the scene the fixture stands in (a name in CONFIG/scenes or a YAML path)");
  po::variables_map vm;
  if (const std::optional<int> exit = leaf_probe::tools::parseCommandLine(argc, argv, "calibrate_sim", options, vm)) {
    return *exit;
  }
  if (out.empty() && teach.empty()) {
    std::cerr << "calibrate_sim: --out is required\n" << options;
    return 2;
  }

  RobotConfig robot_config;
  auto arm = CollisionModelArm::fromRobotConfigFile(config_dir + "/robot.yaml", &robot_config);
  if (!arm) return fail(arm.error());
  const RobotConfig* robot = &robot_config;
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
  setup.arm = arm->get();
  CalibrationRoutineConfig routine;
  if (seed != 0) {
    routine.seed = seed;
    setup.world.seed = seed + 1000;
  }

  if (routine_config.empty()) routine_config = config_dir + "/calibration_routine.yaml";
  if (!teach.empty()) {
    auto file = loadCalibrationRoutineFile(routine_config);
    if (!file) return fail(file.error());
    if (!file->fixture.tcp_point_m) return fail(routine_config + ": fixture.tcp_point_m is not set");
    auto taught = teachTcpJoints(setup, *file->fixture.tcp_point_m, poses, seed == 0 ? 5 : seed);
    if (!taught) return fail(taught.error());
    if (auto s = writeTaughtJoints(teach, *taught); !s) return fail(s.error());
    std::printf("wrote %zu taught TCP poses to %s\n", taught->size(), teach.c_str());
    return 0;
  }
  Result<SimCalibrationReport> report = Error{"not run"};
  if (guided) {
    auto file = loadCalibrationRoutineFile(routine_config);
    if (!file) return fail(file.error());
    if (seed != 0) file->routine.seed = seed;
    const std::string scene_path =
        scene_name.find('/') == std::string::npos ? config_dir + "/scenes/" + scene_name + ".yaml" : scene_name;
    auto scene_config = loadSceneFile(scene_path);
    if (!scene_config) return fail(scene_config.error());
    auto scene = buildScene(*scene_config);
    if (!scene) return fail(scene.error());
    report = runGuidedSimulatedCalibration(setup, *scene, *file, out);
  } else {
    report = runSimulatedCalibration(setup, routine, out);
  }
  if (!report) return fail(report.error());
  std::printf("%s", report->table.c_str());
  std::printf("wrote %s/calibration_report.json and the calibration files\n", out.c_str());
  return 0;
}
