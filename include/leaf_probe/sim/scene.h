// A simulated growth chamber: walls, the robot's mobile base, pots and procedural plants, read from a strict YAML
// scene file (config/scenes/*.yaml) and built into one labelled triangle mesh in base_link.
#pragma once

#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "leaf_probe/common/result.h"
#include "leaf_probe/sim/mesh.h"
#include "leaf_probe/sim/plant_model.h"

namespace leaf_probe {

struct ChamberConfig {
  Eigen::Vector3d interior_min_m{0.35, -0.90, -0.55};  // floor level is interior_min_m.z
  Eigen::Vector3d interior_max_m{1.35, 0.90, 1.00};    // walls reach interior_max_m.z; no ceiling
  double wall_thickness_m = 0.05;
  bool open_front = true;  // the x = interior_min side faces the robot and has no wall
  bool mobile_base = true;
  Eigen::Vector3d mobile_base_min_m{-0.40, -0.35, -0.60};
  Eigen::Vector3d mobile_base_max_m{0.40, 0.35, -0.01};
};

struct PotConfig {
  double x_m = 0.85;
  double y_m = 0.0;
  double diameter_m = 0.28;
  double height_m = 0.20;
  double soil_depth_m = 0.02;  // soil surface below the rim
  double turn_deg = 0.0;       // the pot (and its plant) turned about its vertical axis, counter-clockwise
  bool has_plant = true;
  PlantSpec plant;
};

/// A rigid box standing in the chamber (the paper's calibration block): `size_m` along its own axes, centred at
/// `centre_m`, turned by `rpy_deg` (URDF convention, R = Rz Ry Rx). Scene YAML: `blocks: [{name, size_m, centre_m,
/// rpy_deg}]`.
struct BlockConfig {
  std::string name = "block";
  Eigen::Vector3d size_m{0.09, 0.09, 0.03};
  Eigen::Vector3d centre_m{0.8, 0.0, 0.0};
  Eigen::Vector3d rpy_deg = Eigen::Vector3d::Zero();
};

struct SceneConfig {
  std::string name;
  ChamberConfig chamber;
  std::vector<PotConfig> pots;
  std::vector<BlockConfig> blocks;
};

/// Strict loader: unknown keys, unknown species, pots outside the chamber or overlapping each other are errors
/// naming the file and key.
Result<SceneConfig> loadSceneConfig(const YAML::Node& node, const std::string& file);
Result<SceneConfig> loadSceneFile(const std::string& path);
/// config/scenes/<name>.yaml of the source tree.
std::string sceneFilePath(const std::string& name);
/// A scene given as a file (an existing path, as it is) or by name (sceneFilePath), as the sim nodes and tools take it.
std::string sceneFileOf(const std::string& name_or_file);

struct Scene {
  SceneConfig config;
  TriangleMesh mesh;                 // base_link, metres
  std::vector<SurfaceLabel> labels;  // indexed by TriangleMesh::triangle_labels
  int plant_count = 0;
  /// Soil-surface centre of plant i (base of its stem), base_link.
  std::vector<Eigen::Vector3d> plant_origins;
};

Result<Scene> buildScene(const SceneConfig& config);

}  // namespace leaf_probe
