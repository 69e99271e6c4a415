// calibrate_profilometer: profilometer to flange by planar constraints (Carlson et al. 2015) from a session
// folder (lines on a flat plate in several poses + flange poses); prints the RMS point-to-plane per plane and
// overall per iteration (paper Figure 8), writes the calibration file and optionally the plot.
//   calibrate_profilometer --session DIR --out config/calibration/profilometer.yaml --plot fig8.png
#include <boost/program_options.hpp>
#include <cstdio>
#include <iostream>

#include "command_line.h"
#include "leaf_probe/calibration/calibration_session.h"
#include "leaf_probe/geometry/pose.h"

namespace po = boost::program_options;
using namespace leaf_probe;

int main(int argc, char** argv) {
  po::options_description options(
      "calibrate_profilometer: profilometer to flange (profilometer_samples.yaml + profilometer_points.csv)");
  std::string session, out, plot;
  options.add_options()("help,h", "this help")("session", po::value(&session), "session folder")(
      "out", po::value(&out), "calibration file to write, e.g. config/calibration/profilometer.yaml")(
      "plot", po::value(&plot), "also write the convergence plot (PNG, like the paper's Figure 8)");
  po::variables_map vm;
  if (const std::optional<int> exit =
          leaf_probe::tools::parseCommandLine(argc, argv, "calibrate_profilometer", options, vm)) {
    return *exit;
  }
  if (session.empty() || out.empty()) {
    std::cerr << "calibrate_profilometer: --session and --out are required\n" << options;
    return 2;
  }
  auto solution = solveProfilometerSession(session);
  if (!solution) {
    std::cerr << "calibrate_profilometer: " << solution.error() << "\n";
    return 1;
  }
  const ProfilometerCalibrationResult& r = solution->result;
  std::printf("%d plate poses, %d lines, %d points\n%s", r.planes, r.lines, r.points,
              formatConvergenceTable(r).c_str());
  const Isometry& X = r.T_flange_scanner;
  const Eigen::Vector3d rpy = rpyFromRotation(X.linear()) * 180.0 / M_PI;
  std::printf("%s in %d iterations; T_flange_profilometer: xyz (m) %.5f %.5f %.5f  rpy (deg) %.3f %.3f %.3f\n",
              r.converged ? "converged" : "NOT converged", r.solver_iterations, X.translation().x(),
              X.translation().y(), X.translation().z(), rpy.x(), rpy.y(), rpy.z());
  for (const std::string& w : r.warnings) std::printf("warning: %s\n", w.c_str());
  if (!plot.empty()) {
    if (auto status = writeConvergencePlot(r, plot); !status) {
      std::cerr << "calibrate_profilometer: " << status.error() << "\n";
      return 1;
    }
    std::printf("wrote %s\n", plot.c_str());
  }
  if (auto status = writeMountCalibration(solution->file, "profilometer", out); !status) {
    std::cerr << "calibrate_profilometer: " << status.error() << "\n";
    return 1;
  }
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
