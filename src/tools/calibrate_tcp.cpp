// calibrate_tcp: the probe tip (TCP) from a recorded pose file, paper Eq. 3: prints the tip offset in the flange
// frame and the standard errors of the mean tip position in base_link (paper Table 1), writes the calibration file.
//   calibrate_tcp --session results/calibration/sessions/tcp --out config/calibration/tcp.yaml
#include <boost/program_options.hpp>
#include <cstdio>
#include <iostream>

#include "command_line.h"
#include "leaf_probe/calibration/calibration_session.h"

namespace po = boost::program_options;
using namespace leaf_probe;

int main(int argc, char** argv) {
  po::options_description options(
      "calibrate_tcp: probe tip from flange poses touching one point (tcp_poses.yaml in the session folder)");
  std::string session, out;
  options.add_options()("help,h", "this help")("session", po::value(&session), "session folder (tcp_poses.yaml)")(
      "out", po::value(&out), "calibration file to write, e.g. config/calibration/tcp.yaml");
  po::variables_map vm;
  if (const std::optional<int> exit = leaf_probe::tools::parseCommandLine(argc, argv, "calibrate_tcp", options, vm)) {
    return *exit;
  }
  if (session.empty() || out.empty()) {
    std::cerr << "calibrate_tcp: --session and --out are required\n" << options;
    return 2;
  }
  auto solution = solveTcpSession(session);
  if (!solution) {
    std::cerr << "calibrate_tcp: " << solution.error() << "\n";
    return 1;
  }
  const TcpCalibrationResult& r = solution->result;
  std::printf("poses %d (%d pairs), rotation spread %.3f, Eq. 3 residual RMS %.3f mm, max tip deviation %.3f mm\n",
              r.num_poses, r.num_pairs, r.rotation_spread, r.residual_rms_m * 1e3, r.max_tip_deviation_m * 1e3);
  std::printf("tip in flange (m)         %.5f %.5f %.5f\n", r.tip_in_flange_m.x(), r.tip_in_flange_m.y(),
              r.tip_in_flange_m.z());
  std::printf("Table 1: standard error of the mean tip position in base (mm)  X %.3f  Y %.3f  Z %.3f\n",
              r.tip_in_base_standard_error_m.x() * 1e3, r.tip_in_base_standard_error_m.y() * 1e3,
              r.tip_in_base_standard_error_m.z() * 1e3);
  if (auto status = writeTcpCalibration(solution->file, out); !status) {
    std::cerr << "calibrate_tcp: " << status.error() << "\n";
    return 1;
  }
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
