// sim_scene: inspect a simulated chamber without ROS. Writes the ground truth (leaf PLY with labels and true
// normals, whole-scene PLY, label table), renders a Kinect depth image seen from above, or answers a
// closest-leaf query.
//   sim_scene --scene mockup_four_plants --export /tmp/mockup
//   sim_scene --scene maize_twisted --depth-png /tmp/maize.png --camera 0.8,0,0.75
//   sim_scene --scene soybean_trifoliate --query 0.85,0,-0.2
#include <boost/program_options.hpp>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "command_line.h"
#include "leaf_probe/sim/ground_truth.h"
#include "leaf_probe/sim/kinect_model.h"
#include "leaf_probe/sim/scene.h"

namespace po = boost::program_options;
using namespace leaf_probe;

namespace {

bool parsePoint(const std::string& s, Eigen::Vector3d& p) {
  std::stringstream ss(s);
  char c1 = 0, c2 = 0;
  ss >> p.x() >> c1 >> p.y() >> c2 >> p.z();
  return !ss.fail() && c1 == ',' && c2 == ',' && p.allFinite();
}

}  // namespace

int main(int argc, char** argv) {
  po::options_description options("sim_scene options");
  std::string scene_name, export_prefix, depth_png, depth_view, camera, query;
  options.add_options()("help,h", "this help")("scene", po::value(&scene_name)->default_value("mockup_four_plants"),
                                               "scene name (config/scenes) or YAML path")(
      "export", po::value(&export_prefix), "write <prefix>_leaves.ply, <prefix>_scene.ply, <prefix>_labels.yaml")(
      "depth-png", po::value(&depth_png), "render a Kinect depth image (16-bit PNG, mm)")(
      "depth-view", po::value(&depth_view), "also write a false-colour 8-bit view of the depth image")(
      "camera", po::value(&camera)->default_value("0.75,0,0.75"), "camera position x,y,z (looking down), base_link")(
      "query", po::value(&query), "closest leaf point to x,y,z");
  po::variables_map vm;
  if (const std::optional<int> exit = leaf_probe::tools::parseCommandLine(argc, argv, "sim_scene", options, vm)) {
    return *exit;
  }
  const bool is_path = scene_name.find('/') != std::string::npos || scene_name.find(".yaml") != std::string::npos;
  auto config = loadSceneFile(is_path ? scene_name : sceneFilePath(scene_name));
  if (!config) {
    std::cerr << "sim_scene: " << config.error() << "\n";
    return 1;
  }
  auto scene = buildScene(*config);
  if (!scene) {
    std::cerr << "sim_scene: " << scene.error() << "\n";
    return 1;
  }
  int leaves = 0;
  for (const auto& l : scene->labels) leaves += l.kind == SurfaceKind::kLeaf;
  std::cout << "scene " << scene->config.name << ": " << scene->plant_count << " plants, " << leaves << " leaves, "
            << scene->mesh.size() << " triangles\n";
  if (!export_prefix.empty()) {
    if (auto s = exportGroundTruth(*scene, export_prefix); !s) {
      std::cerr << "sim_scene: " << s.error() << "\n";
      return 1;
    }
    std::cout << "wrote " << export_prefix << "_leaves.ply, " << export_prefix << "_scene.ply, " << export_prefix
              << "_labels.yaml\n";
  }
  if (!depth_png.empty()) {
    Eigen::Vector3d position;
    if (!parsePoint(camera, position)) {
      std::cerr << "sim_scene: --camera needs x,y,z\n";
      return 2;
    }
    auto caster = RayCaster::create(scene->mesh);
    if (!caster) {
      std::cerr << "sim_scene: " << caster.error() << "\n";
      return 1;
    }
    KinectModel kinect(KinectConfig{}, **caster);
    Isometry T_base_camera = Isometry::Identity();
    T_base_camera.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
    T_base_camera.translation() = position;
    const cv::Mat depth_mm = kinect.render(T_base_camera).depth_mm;
    if (!cv::imwrite(depth_png, depth_mm)) {
      std::cerr << "sim_scene: cannot write " << depth_png << "\n";
      return 1;
    }
    std::cout << "wrote " << depth_png << "\n";
    if (!depth_view.empty()) {
      double lo = 0.0, hi = 0.0;
      cv::minMaxLoc(depth_mm, &lo, &hi, nullptr, nullptr, depth_mm > 0);
      cv::Mat scaled, view;
      depth_mm.convertTo(scaled, CV_8U, -255.0 / std::max(1.0, hi - lo), 255.0 * hi / std::max(1.0, hi - lo));
      cv::applyColorMap(scaled, view, cv::COLORMAP_JET);
      view.setTo(cv::Scalar(0, 0, 0), depth_mm == 0);
      if (!cv::imwrite(depth_view, view)) {
        std::cerr << "sim_scene: cannot write " << depth_view << "\n";
        return 1;
      }
    }
  }
  if (!query.empty()) {
    Eigen::Vector3d p;
    if (!parsePoint(query, p)) {
      std::cerr << "sim_scene: --query needs x,y,z\n";
      return 2;
    }
    auto gt = GroundTruth::create(*scene);
    if (!gt) {
      std::cerr << "sim_scene: " << gt.error() << "\n";
      return 1;
    }
    const SurfaceQuery q = (*gt)->closest(p, 10.0);
    if (!q.found) {
      std::cout << "no leaf within 10 m\n";
      return 0;
    }
    std::cout << "closest leaf point " << q.point.transpose() << " normal " << q.normal.transpose() << " distance "
              << q.distance_m << " m label " << q.label << " (" << scene->labels[q.label].name << ")\n";
  }
  return 0;
}
