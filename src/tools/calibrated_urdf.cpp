// calibrated_urdf: prints the URDF with the sensor and probe-tip joints set from the calibration files, for
// robot_description (launch/view.launch), so that tf carries the calibration rather than the CAD values.
//   calibrated_urdf --urdf config/urdf/ur10_leaf_probe.urdf --calibration config/calibration
#include <boost/program_options.hpp>
#include <fstream>
#include <iostream>
#include <sstream>

#include "command_line.h"
#include "leaf_probe/calibration/calibration_files.h"
#include "leaf_probe/common/package_paths.h"

namespace po = boost::program_options;
using namespace leaf_probe;

int main(int argc, char** argv) {
  po::options_description options("calibrated_urdf: the URDF with the calibrated sensor and tip joints");
  std::string urdf_path = packageDir() + "/config/urdf/ur10_leaf_probe.urdf";
  std::string calibration = packageDir() + "/config/calibration";
  options.add_options()("help,h", "this help")("urdf", po::value(&urdf_path)->default_value(urdf_path), "URDF")(
      "calibration", po::value(&calibration)->default_value(calibration), "folder with the calibration files");
  po::variables_map vm;
  if (const std::optional<int> exit = leaf_probe::tools::parseCommandLine(argc, argv, "calibrated_urdf", options, vm)) {
    return *exit;
  }
  std::ifstream in(urdf_path);
  if (!in) {
    std::cerr << "calibrated_urdf: cannot read " << urdf_path << "\n";
    return 1;
  }
  std::stringstream text;
  text << in.rdbuf();
  auto cad = sensingUnitFromUrdf(text.str());
  if (!cad) {
    std::cerr << "calibrated_urdf: " << urdf_path << ": " << cad.error() << "\n";
    return 1;
  }
  std::vector<std::string> warnings;
  auto frames = applyCalibration(*cad, calibration, nullptr, &warnings);
  if (!frames) {
    std::cerr << "calibrated_urdf: " << frames.error() << "\n";
    return 1;
  }
  for (const std::string& w : warnings) std::cerr << "calibrated_urdf: warning: " << w << "\n";
  auto urdf = urdfWithCalibration(text.str(), *frames);
  if (!urdf) {
    std::cerr << "calibrated_urdf: " << urdf.error() << "\n";
    return 1;
  }
  std::cout << *urdf;
  return 0;
}
