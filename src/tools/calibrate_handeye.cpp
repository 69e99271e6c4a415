// calibrate_handeye: Kinect hand-eye calibration from a session folder (IR images of a chessboard + flange poses):
// OpenCV chessboard detection and cv::calibrateHandEye (PARK); prints the mount, the residuals and warnings for
// degenerate pose sets, writes the calibration file.
//   calibrate_handeye --session results/calibration/sessions/handeye --out config/calibration/kinect_handeye.yaml
#include <boost/program_options.hpp>
#include <cstdio>
#include <iostream>

#include "command_line.h"
#include "leaf_probe/calibration/calibration_session.h"
#include "leaf_probe/geometry/pose.h"

namespace po = boost::program_options;
using namespace leaf_probe;

int main(int argc, char** argv) {
  po::options_description options("calibrate_handeye: Kinect to flange (handeye_samples.yaml + IR images)");
  std::string session, out;
  options.add_options()("help,h", "this help")("session", po::value(&session), "session folder")(
      "out", po::value(&out), "calibration file to write, e.g. config/calibration/kinect_handeye.yaml");
  po::variables_map vm;
  if (const std::optional<int> exit =
          leaf_probe::tools::parseCommandLine(argc, argv, "calibrate_handeye", options, vm)) {
    return *exit;
  }
  if (session.empty() || out.empty()) {
    std::cerr << "calibrate_handeye: --session and --out are required\n" << options;
    return 2;
  }
  auto solution = solveHandEyeSession(session);
  if (!solution) {
    std::cerr << "calibrate_handeye: " << solution.error() << "\n";
    return 1;
  }
  for (const std::string& m : solution->missed) std::printf("no target: %s\n", m.c_str());
  for (const std::string& m : solution->rejected) std::printf("view left out: %s\n", m.c_str());
  const HandEyeResult& r = solution->result;
  const Isometry& X = r.T_flange_camera;
  const Eigen::Vector3d rpy = rpyFromRotation(X.linear()) * 180.0 / M_PI;
  std::printf("target seen in %d of %d images, reprojection RMS %.3f px\n", solution->detected, solution->images,
              solution->reprojection_rms_px);
  std::printf("T_flange_kinect: xyz (m) %.5f %.5f %.5f  rpy (deg) %.3f %.3f %.3f\n", X.translation().x(),
              X.translation().y(), X.translation().z(), rpy.x(), rpy.y(), rpy.z());
  std::printf(
      "residuals: target in base scatters %.3f mm, %.3f deg RMS; largest rotation %.1f deg, axis spread %.3f, "
      "conditioning %.3f\n",
      r.residual_mm, r.residual_deg, r.max_rotation_deg, r.axis_spread, r.conditioning);
  for (const std::string& w : r.warnings) std::printf("warning: %s\n", w.c_str());
  if (auto status = writeMountCalibration(solution->file, "kinect_handeye", out); !status) {
    std::cerr << "calibrate_handeye: " << status.error() << "\n";
    return 1;
  }
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
