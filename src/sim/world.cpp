#include "leaf_probe/sim/world.h"

#include <cmath>
#include <random>

#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

void readPose(YamlReader& parent, const std::string& key, Isometry& T) {
  if (!parent.has(key)) return;
  YamlReader r = parent.child(key);
  std::vector<double> xyz{T.translation().x(), T.translation().y(), T.translation().z()};
  const Eigen::Vector3d rpy0 = rpyFromRotation(T.linear()) / kDegToRad;
  std::vector<double> rpy{rpy0.x(), rpy0.y(), rpy0.z()};
  r.read("xyz_m", xyz, 3);
  r.read("rpy_deg", rpy, 3);
  if (xyz.size() != 3 || rpy.size() != 3) return;
  for (double v : xyz) {
    if (!std::isfinite(v) || std::abs(v) > 2.0) r.fail("xyz_m", "must be finite and within 2 m of the flange");
  }
  T = poseFromXyzRpy(Eigen::Vector3d(xyz[0], xyz[1], xyz[2]), Eigen::Vector3d(rpy[0], rpy[1], rpy[2]) * kDegToRad);
}

}  // namespace

WorldConfig::WorldConfig() {
  // CAD (URDF): kinect (-0.09, 0, 0.07) rpy 0; profilometer (0.076, 0, 0.094) yaw -90 deg; tip (0.0866, 0.0268,
  // 0.2485). The assembled unit is a few mm and tenths of a degree off.
  T_flange_kinect = poseFromXyzRpy({-0.0868, 0.0027, 0.0731}, Eigen::Vector3d(0.45, -0.35, 0.6) * kDegToRad);
  T_flange_profilometer = poseFromXyzRpy({0.0786, -0.0023, 0.0912}, Eigen::Vector3d(0.3, -0.25, -90.4) * kDegToRad);
  encoder_offset_rad << 6e-5, -5e-5, 4e-5, -6e-5, 7e-5, -3e-5;
}

WorldConfig perfectWorld(const Eigen::Vector3d& tip_in_flange_m, const Isometry& T_flange_kinect,
                         const Isometry& T_flange_profilometer) {
  WorldConfig w;
  w.tip_in_flange_m = tip_in_flange_m;
  w.T_flange_kinect = T_flange_kinect;
  w.T_flange_profilometer = T_flange_profilometer;
  w.encoder_offset_rad.setZero();
  w.encoder_noise_rad = 0.0;
  w.profilometer_start_delay_s = 0.0;
  w.profilometer_jitter_s = 0.0;
  w.kinect_depth_bias_m = 0.0;
  w.tcp_touch_sigma_m = 0.0;
  return w;
}

Result<WorldConfig> loadWorldConfig(const YAML::Node& node, const std::string& file) {
  WorldConfig w;
  YamlReader r(node, file, "world");
  std::vector<double> tip{w.tip_in_flange_m.x(), w.tip_in_flange_m.y(), w.tip_in_flange_m.z()};
  r.read("tip_in_flange_m", tip, 3);
  if (tip.size() == 3) w.tip_in_flange_m = Eigen::Vector3d(tip[0], tip[1], tip[2]);
  if (!w.tip_in_flange_m.allFinite() || w.tip_in_flange_m.norm() > 2.0) r.fail("tip_in_flange_m", "must be finite");
  readPose(r, "T_flange_kinect", w.T_flange_kinect);
  readPose(r, "T_flange_profilometer", w.T_flange_profilometer);
  std::vector<double> offsets(w.encoder_offset_rad.data(), w.encoder_offset_rad.data() + kNumJoints);
  r.read("encoder_offset_rad", offsets, kNumJoints);
  if (offsets.size() == static_cast<size_t>(kNumJoints)) {
    for (int i = 0; i < kNumJoints; ++i) {
      if (!std::isfinite(offsets[i]) || std::abs(offsets[i]) > 0.1) r.fail("encoder_offset_rad", "must be in +-0.1");
      w.encoder_offset_rad(i) = offsets[i];
    }
  }
  r.read("encoder_noise_rad", w.encoder_noise_rad, 0.0, 0.01);
  r.read("controller_accel_mps2", w.controller_accel_mps2, 0.01, 20.0);
  r.read("controller_blend_s", w.controller_blend_s, 0.0, 1.0);
  r.read("profilometer_start_delay_s", w.profilometer_start_delay_s, -0.5, 0.5);
  r.read("profilometer_jitter_s", w.profilometer_jitter_s, 0.0, 0.01);
  r.read("profilometer_dropout_probability", w.profilometer_dropout_probability, 0.0, 1.0);
  r.read("profilometer_dropout_fraction", w.profilometer_dropout_fraction, 0.0, 0.9);
  r.read("kinect_depth_bias_m", w.kinect_depth_bias_m, -0.1, 0.1);
  r.read("tcp_touch_sigma_m", w.tcp_touch_sigma_m, 0.0, 0.01);
  constexpr int kMaxDay = 3650;
  r.read("day", w.day, 0, kMaxDay);
  r.read("pot_turn_deg", w.pot_turn_deg, 0.0, 180.0);
  r.read("pot_shift_m", w.pot_shift_m, 0.0, 0.1);
  r.read("seed", w.seed);
  if (auto s = r.finish(); !s) return Error{s.error()};
  return w;
}

PotMove potMoveOnDay(const WorldConfig& world, int day, size_t pot) {
  PotMove move;
  constexpr unsigned kPotMoveStream = 0x706f74;  // apart from every other draw of the world seed
  for (int d = 1; d <= day; ++d) {
    std::seed_seq seq{world.seed, kPotMoveStream, static_cast<unsigned>(d), static_cast<unsigned>(pot)};
    std::mt19937 rng(seq);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    move.turn_deg += world.pot_turn_deg * (2.0 * unit(rng) - 1.0);
    const double radius = world.pot_shift_m * std::sqrt(unit(rng));
    const double angle = 2.0 * M_PI * unit(rng);
    if (d == day) move.shift_m = radius * Eigen::Vector2d(std::cos(angle), std::sin(angle));
  }
  return move;
}

SceneConfig sceneOnDay(const SceneConfig& scene, const WorldConfig& world) {
  if (world.day == 0) return scene;
  SceneConfig out = scene;
  for (size_t i = 0; i < out.pots.size(); ++i) {
    PotConfig& pot = out.pots[i];
    const PotMove move = potMoveOnDay(world, world.day, i);
    pot.turn_deg += move.turn_deg;
    pot.x_m += move.shift_m.x();
    pot.y_m += move.shift_m.y();
    PlantSpec& plant = pot.plant;
    plant.age_days = plant.age_days.value_or(referenceAgeDays(plant.species)) + world.day;
  }
  return out;
}

}  // namespace leaf_probe
