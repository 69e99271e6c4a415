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
  options.add_options()("help,h", "this help")("out", po::value(&out), "output folder")(
      "config", po::value(&config_dir)->default_value(config_dir), "config folder (robot.yaml, sim.yaml)");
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
  const CalibrationRoutineConfig routine;

  const std::string sessions = out + "/sessions";
  if (auto s = runTcpRoutine(setup, routine, sessions + "/tcp"); !s) return fail(s.error());
  if (auto s = runHandEyeRoutine(setup, routine, sessions + "/handeye"); !s) return fail(s.error());
  if (auto s = runProfilometerRoutine(setup, routine, sessions + "/profilometer"); !s) return fail(s.error());

  auto tcp = solveTcpSession(sessions + "/tcp");
  if (!tcp) return fail(tcp.error());
  auto handeye = solveHandEyeSession(sessions + "/handeye");
  if (!handeye) return fail(handeye.error());
  auto prof = solveProfilometerSession(sessions + "/profilometer");
  if (!prof) return fail(prof.error());
  for (const std::string& w : handeye->result.warnings) std::printf("hand-eye warning: %s\n", w.c_str());
  for (const std::string& w : prof->result.warnings) std::printf("profilometer warning: %s\n", w.c_str());

  tcp->file.source = "calibrate_sim (simulated world), session " + sessions + "/tcp";
  handeye->file.source = "calibrate_sim (simulated world), session " + sessions + "/handeye";
  prof->file.source = "calibrate_sim (simulated world), session " + sessions + "/profilometer";
  if (auto s = writeTcpCalibration(tcp->file, out + "/" + kTcpCalibrationFile); !s) return fail(s.error());
  if (auto s = writeMountCalibration(handeye->file, "kinect_handeye", out + "/" + kKinectCalibrationFile); !s) {
    return fail(s.error());
  }
  if (auto s = writeMountCalibration(prof->file, "profilometer", out + "/" + kProfilometerCalibrationFile); !s) {
    return fail(s.error());
  }
  const std::string table = formatConvergenceTable(prof->result);
  std::ofstream(out + "/profilometer_convergence.txt") << table;
  if (auto s = writeConvergencePlot(prof->result, out + "/profilometer_convergence.png"); !s) return fail(s.error());

  const WorldConfig& w = *world;
  const double tcp_mm = (tcp->result.tip_in_flange_m - w.tip_in_flange_m).norm() * 1e3;
  const double tcp_cad_mm = (cad->tip_in_flange_m - w.tip_in_flange_m).norm() * 1e3;
  const Isometry& X_k = handeye->result.T_flange_camera;
  const Isometry& X_p = prof->result.T_flange_scanner;
  const double he_mm = translationError(X_k, w.T_flange_kinect) * 1e3;
  const double he_deg = rotationErrorDeg(X_k, w.T_flange_kinect);
  const double pr_mm = translationError(X_p, w.T_flange_profilometer) * 1e3;
  const double pr_deg = rotationErrorDeg(X_p, w.T_flange_profilometer);
  const double rms_mm = prof->result.iterations.back().rms_m * 1e3;

  std::printf("\nprofilometer convergence (RMS point-to-plane, mm):\n%s", table.c_str());
  std::printf("\n%-14s %12s %12s %12s %12s  %s\n", "calibration", "error mm", "error deg", "CAD mm", "CAD deg",
              "figures");
  std::printf("%-14s %12.3f %12s %12.3f %12s  SE %.3f/%.3f/%.3f mm (paper 0.16/0.16/0.17)\n", "tcp", tcp_mm, "-",
              tcp_cad_mm, "-", tcp->file.standard_error_mm.x(), tcp->file.standard_error_mm.y(),
              tcp->file.standard_error_mm.z());
  std::printf("%-14s %12.3f %12.3f %12.3f %12.3f  %d poses, residual %.3f mm / %.3f deg, reprojection %.3f px\n",
              "kinect", he_mm, he_deg, translationError(cad->T_flange_kinect, w.T_flange_kinect) * 1e3,
              rotationErrorDeg(cad->T_flange_kinect, w.T_flange_kinect), handeye->result.samples,
              handeye->result.residual_mm, handeye->result.residual_deg, handeye->reprojection_rms_px);
  std::printf("%-14s %12.3f %12.3f %12.3f %12.3f  %d iterations, RMS %.3f mm (paper 0.39)\n", "profilometer", pr_mm,
              pr_deg, translationError(cad->T_flange_profilometer, w.T_flange_profilometer) * 1e3,
              rotationErrorDeg(cad->T_flange_profilometer, w.T_flange_profilometer), prof->result.solver_iterations,
              rms_mm);

  std::ofstream json(out + "/calibration_report.json");
  json << "{\"tcp\": {\"error_mm\": " << tcp_mm << ", \"cad_error_mm\": " << tcp_cad_mm << ", \"standard_error_mm\": ["
       << tcp->file.standard_error_mm.x() << ", " << tcp->file.standard_error_mm.y() << ", "
       << tcp->file.standard_error_mm.z() << "]}, \"handeye\": {\"error_mm\": " << he_mm
       << ", \"error_deg\": " << he_deg << ", \"residual_mm\": " << handeye->result.residual_mm
       << ", \"residual_deg\": " << handeye->result.residual_deg << ", \"poses\": " << handeye->result.samples
       << "}, \"profilometer\": {\"error_mm\": " << pr_mm << ", \"error_deg\": " << pr_deg
       << ", \"iterations\": " << prof->result.solver_iterations << ", \"rms_mm\": " << rms_mm
       << ", \"planes\": " << prof->result.planes << ", \"lines\": " << prof->result.lines << "}}\n";
  if (!json) return fail(out + "/calibration_report.json: write failed");
  std::printf("wrote %s/calibration_report.json and the calibration files\n", out.c_str());
  return 0;
}
