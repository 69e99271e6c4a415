#include "leaf_probe/sim/scene.h"
#include "leaf_probe/common/package_paths.h"

#include <cmath>
#include <filesystem>

#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {
namespace {

constexpr int kPotSides = 32;
constexpr double kPotWallThicknessM = 0.005;

void readPot(const YAML::Node& node, const std::string& file, const std::string& prefix, PotConfig& pot,
             std::vector<std::string>& errors) {
  YamlReader r(node, file, prefix);
  std::array<double, 2> xy{pot.x_m, pot.y_m};
  r.read("position_m", xy);
  pot.x_m = xy[0];
  pot.y_m = xy[1];
  r.read("diameter_m", pot.diameter_m, 0.03, 1.0);
  r.read("height_m", pot.height_m, 0.02, 1.0);
  r.read("soil_depth_m", pot.soil_depth_m, 0.0, 0.2);
  r.read("turn_deg", pot.turn_deg, -360.0, 360.0);
  if (r.has("plant")) {
    YamlReader p = r.child("plant");
    std::string species = pot.plant.species;
    p.readEnum("species", species, knownSpecies());
    pot.plant.species = species;
    p.read("seed", pot.plant.seed);
    p.read("height_m", pot.plant.height_m, 0.05, 1.5);
    if (p.has("age_days")) {
      double age = referenceAgeDays(species);
      p.read("age_days", age, 0.0, 365.0);
      pot.plant.age_days = age;
    }
    p.read("leaf_length_scale", pot.plant.leaf_length_scale, 0.1, 5.0);
    p.read("leaf_width_scale", pot.plant.leaf_width_scale, 0.1, 5.0);
    p.read("droop_scale", pot.plant.droop_scale, 0.0, 5.0);
    p.read("leaf_count", pot.plant.leaf_count, 0, 40);
  } else {
    pot.has_plant = false;
  }
  if (pot.soil_depth_m >= pot.height_m) r.fail("soil_depth_m", "must be smaller than height_m");
  if (auto status = r.finish(); !status) errors.push_back(status.error());
}

}  // namespace

std::string sceneFilePath(const std::string& name) { return packageDir() + "/config/scenes/" + name + ".yaml"; }

std::string sceneFileOf(const std::string& name_or_file) {
  return std::filesystem::exists(name_or_file) ? name_or_file : sceneFilePath(name_or_file);
}

Result<SceneConfig> loadSceneConfig(const YAML::Node& node, const std::string& file) {
  SceneConfig config;
  std::vector<std::string> errors;
  YamlReader top(node, file, "");
  YamlReader r = top.child("scene");
  if (!top.has("scene")) top.fail("scene", "missing");
  r.read("name", config.name);
  YamlReader c = r.child("chamber");
  ChamberConfig& ch = config.chamber;
  c.read("interior_min_m", ch.interior_min_m);
  c.read("interior_max_m", ch.interior_max_m);
  c.read("wall_thickness_m", ch.wall_thickness_m, 0.001, 0.5);
  c.read("open_front", ch.open_front);
  c.read("mobile_base", ch.mobile_base);
  c.read("mobile_base_min_m", ch.mobile_base_min_m);
  c.read("mobile_base_max_m", ch.mobile_base_max_m);
  if (!(ch.interior_min_m.array() < ch.interior_max_m.array()).all()) {
    c.fail("interior_max_m", "must exceed interior_min_m on every axis");
  }
  if (!(ch.mobile_base_min_m.array() < ch.mobile_base_max_m.array()).all()) {
    c.fail("mobile_base_max_m", "must exceed mobile_base_min_m on every axis");
  }
  const YAML::Node pots = r.raw("pots");
  if (pots && !pots.IsSequence()) {
    r.fail("pots", "expected a list of pots");
  } else if (pots) {
    for (size_t i = 0; i < pots.size(); ++i) {
      PotConfig pot;
      const std::string prefix = "scene.pots[" + std::to_string(i) + "]";
      readPot(pots[i], file, prefix, pot, errors);
      const double radius = 0.5 * pot.diameter_m;
      if (pot.x_m - radius < ch.interior_min_m.x() || pot.x_m + radius > ch.interior_max_m.x() ||
          pot.y_m - radius < ch.interior_min_m.y() || pot.y_m + radius > ch.interior_max_m.y() ||
          ch.interior_min_m.z() + pot.height_m > ch.interior_max_m.z()) {
        errors.push_back(file + ": " + prefix + ": pot at (" + std::to_string(pot.x_m) + ", " +
                         std::to_string(pot.y_m) + ") with diameter " + std::to_string(pot.diameter_m) +
                         " m is outside the chamber interior");
      }
      for (size_t j = 0; j < config.pots.size(); ++j) {
        const PotConfig& other = config.pots[j];
        if (std::hypot(pot.x_m - other.x_m, pot.y_m - other.y_m) < radius + 0.5 * other.diameter_m) {
          errors.push_back(file + ": " + prefix + ": overlaps scene.pots[" + std::to_string(j) + "]");
        }
      }
      config.pots.push_back(pot);
    }
  }
  const YAML::Node blocks = r.raw("blocks");
  if (blocks && !blocks.IsSequence()) {
    r.fail("blocks", "expected a list of {name, size_m, centre_m, rpy_deg}");
  } else if (blocks) {
    for (size_t i = 0; i < blocks.size(); ++i) {
      YamlReader b(blocks[i], file, "scene.blocks[" + std::to_string(i) + "]");
      BlockConfig block;
      b.read("name", block.name);
      b.read("size_m", block.size_m);
      b.read("centre_m", block.centre_m);
      b.read("rpy_deg", block.rpy_deg);
      if (!(block.size_m.array() > 0.0).all()) b.fail("size_m", "must be positive on every axis");
      if (auto status = b.finish(); !status) errors.push_back(status.error());
      config.blocks.push_back(block);
    }
  }
  if (auto status = top.finish(); !status) errors.insert(errors.begin(), status.error());
  if (!errors.empty()) {
    std::string all;
    for (const auto& e : errors) all += (all.empty() ? "" : "\n") + e;
    return Error{all};
  }
  return config;
}

Result<SceneConfig> loadSceneFile(const std::string& path) {
  auto node = loadYamlFile(path);
  if (!node) return Error{node.error()};
  return loadSceneConfig(*node, path);
}

Result<Scene> buildScene(const SceneConfig& config) {
  Scene scene;
  scene.config = config;
  auto label = [&scene](SurfaceKind kind, int plant, const std::string& name) {
    scene.labels.push_back({kind, plant, -1, name});
    return static_cast<LabelId>(scene.labels.size() - 1);
  };
  const ChamberConfig& ch = config.chamber;
  const Eigen::Vector3d& lo = ch.interior_min_m;
  const Eigen::Vector3d& hi = ch.interior_max_m;
  const double t = ch.wall_thickness_m;
  scene.mesh.addBox({lo.x(), lo.y() - t, lo.z() - t}, {hi.x() + t, hi.y() + t, lo.z()},
                    label(SurfaceKind::kFloor, -1, "floor"));
  scene.mesh.addBox({hi.x(), lo.y() - t, lo.z()}, {hi.x() + t, hi.y() + t, hi.z()},
                    label(SurfaceKind::kWall, -1, "wall_back"));
  scene.mesh.addBox({lo.x(), lo.y() - t, lo.z()}, {hi.x(), lo.y(), hi.z()},
                    label(SurfaceKind::kWall, -1, "wall_right"));
  scene.mesh.addBox({lo.x(), hi.y(), lo.z()}, {hi.x(), hi.y() + t, hi.z()}, label(SurfaceKind::kWall, -1, "wall_left"));
  if (!ch.open_front) {
    scene.mesh.addBox({lo.x() - t, lo.y() - t, lo.z()}, {lo.x(), hi.y() + t, hi.z()},
                      label(SurfaceKind::kWall, -1, "wall_front"));
  }
  if (ch.mobile_base) {
    scene.mesh.addBox(ch.mobile_base_min_m, ch.mobile_base_max_m, label(SurfaceKind::kMobileBase, -1, "mobile_base"));
  }
  for (const BlockConfig& block : config.blocks) {
    constexpr double kDegToRad = M_PI / 180.0;
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(block.rpy_deg.z() * kDegToRad, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(block.rpy_deg.y() * kDegToRad, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(block.rpy_deg.x() * kDegToRad, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    Isometry T_base_block = Isometry::Identity();
    T_base_block.linear() = R;
    T_base_block.translation() = block.centre_m;
    scene.mesh.addBox(T_base_block, block.size_m, label(SurfaceKind::kBlock, -1, block.name));
  }
  for (size_t i = 0; i < config.pots.size(); ++i) {
    const PotConfig& pot = config.pots[i];
    const int plant = static_cast<int>(i);
    const double r = 0.5 * pot.diameter_m;
    const double floor_z = lo.z();
    const double rim_z = floor_z + pot.height_m;
    const LabelId pot_label = label(SurfaceKind::kPot, plant, "pot" + std::to_string(i));
    const Eigen::Vector3d centre(pot.x_m, pot.y_m, floor_z);
    // Outer wall, rim and inner wall down to the soil: slightly tapered like a real nursery pot.
    scene.mesh.addTube({centre, centre + Eigen::Vector3d(0, 0, pot.height_m)}, {0.85 * r, r}, kPotSides, pot_label);
    const Eigen::Vector3d rim(pot.x_m, pot.y_m, rim_z);
    const Eigen::Vector3d soil(pot.x_m, pot.y_m, rim_z - pot.soil_depth_m);
    TriangleMesh inner;
    inner.addTube({rim, soil}, {r - kPotWallThicknessM, r - kPotWallThicknessM - 0.15 * pot.soil_depth_m}, kPotSides,
                  pot_label);
    scene.mesh.append(inner);
    scene.mesh.addDisk(soil, r - kPotWallThicknessM, kPotSides,
                       label(SurfaceKind::kSoil, plant, "soil" + std::to_string(i)));
    scene.plant_origins.push_back(soil);
    if (!pot.has_plant) continue;
    Isometry T_base_plant = Isometry::Identity();
    T_base_plant.translation() = soil;
    // A turned pot turns its plant about the pot axis (the pot itself is round). No turn keeps the exact identity.
    if (pot.turn_deg != 0.0)
      T_base_plant.linear() =
          Eigen::AngleAxisd(pot.turn_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    auto generated = generatePlant(pot.plant, plant, T_base_plant, scene.labels);
    if (!generated) return Error{"pot " + std::to_string(i) + ": " + generated.error()};
    scene.mesh.append(generated->mesh);
    ++scene.plant_count;
  }
  return scene;
}

}  // namespace leaf_probe
