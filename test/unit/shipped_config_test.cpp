// Every YAML file the package ships loads through its strict loader, and no shipped YAML lacks a loader here.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <map>

#include "leaf_probe/calibration/calibration_files.h"
#include "leaf_probe/calibration/guided_routine.h"
#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/common/yaml_config.h"
#include "leaf_probe/driver/ur_driver_config.h"
#include "leaf_probe/fake_ur/fake_ur_controller.h"
#include "leaf_probe/perception/chamber_mapper.h"
#include "leaf_probe/perception/leaf_segmenter.h"
#include "leaf_probe/perception/sweep_assembler.h"
#include "leaf_probe/planning/planner_config.h"
#include "leaf_probe/probing/accuracy_test.h"
#include "leaf_probe/probing/probe_job.h"
#include "leaf_probe/probing/probe_spec.h"
#include "leaf_probe/robot/robot_config.h"
#include "leaf_probe/sim/kinect_model.h"
#include "leaf_probe/sim/motion_audit.h"
#include "leaf_probe/sim/profilometer_model.h"
#include "leaf_probe/sim/scene.h"
#include "leaf_probe/sim/simulated_accuracy.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {
namespace {

namespace fs = std::filesystem;
const fs::path kConfigDir = fs::path(packageDir()) / "config";

template <typename T>
std::string errorOf(const Result<T>& r) {
  return r.ok() ? "" : r.error();
}

/// Loader per shipped file (relative to config/); returns the error text, empty when the file is valid.
const std::map<std::string, std::function<std::string(const YAML::Node&, const std::string&)>>& loaders() {
  static const std::map<std::string, std::function<std::string(const YAML::Node&, const std::string&)>> table = {
      {"robot.yaml", [](const YAML::Node& y, const std::string& f) { return errorOf(loadRobotConfig(y, f)); }},
      {"planner.yaml", [](const YAML::Node& y, const std::string& f) { return errorOf(loadPlannerConfig(y, f)); }},
      {"probes.yaml", [](const YAML::Node& y, const std::string& f) { return errorOf(loadProbeSpecs(y, f)); }},
      {"job.yaml",
       [](const YAML::Node& y, const std::string& f) {
         return errorOf(loadProbeJobConfig(y, f)) + errorOf(loadChamberMapperConfig(y, f));
       }},
      {"perception.yaml",
       [](const YAML::Node& y, const std::string& f) {
         for (const auto& kv : y) {
           const std::string key = kv.first.as<std::string>();
           if (key != "sweep_assembly" && key != "leaf_segmentation") return f + ": unknown section '" + key + "'";
         }
         return errorOf(loadSweepAssemblerConfig(y["sweep_assembly"], f)) +
                errorOf(loadLeafSegmenterConfig(y["leaf_segmentation"], f));
       }},
      {"fake_ur_controller.yaml",
       [](const YAML::Node& y, const std::string& f) {
         return errorOf(loadFakeUrControllerConfig(y["fake_ur_controller"], f));
       }},
      {"ur_driver.yaml",
       [](const YAML::Node& y, const std::string& f) { return errorOf(loadUrDriverConfig(y["ur_driver"], f)); }},
      {"sim.yaml",
       [](const YAML::Node& y, const std::string& f) {
         for (const auto& kv : y) {
           const std::string key = kv.first.as<std::string>();
           if (key != "kinect" && key != "profilometer" && key != "world") {
             return f + ": unknown section '" + key + "'";
           }
         }
         return errorOf(loadKinectConfig(y["kinect"], f)) + errorOf(loadProfilometerConfig(y["profilometer"], f)) +
                errorOf(loadWorldConfig(y["world"], f));
       }},
      {"accuracy.yaml",
       [](const YAML::Node& y, const std::string& f) {
         for (const auto& kv : y) {
           const std::string key = kv.first.as<std::string>();
           if (key != "accuracy" && key != "placement") return f + ": unknown section '" + key + "'";
         }
         return errorOf(loadAccuracyTestConfig(y["accuracy"], f)) +
                errorOf(loadAccuracyPlacementConfig(y["placement"], f));
       }},
      {"sim_auditor.yaml",
       [](const YAML::Node& y, const std::string& f) {
         for (const auto& kv : y) {
           if (kv.first.as<std::string>() != "sim_auditor")
             return f + ": unknown section '" + kv.first.as<std::string>() + "'";
         }
         return errorOf(loadMotionAuditorConfig(y["sim_auditor"], f));
       }},
      {"calibration_routine.yaml",
       [](const YAML::Node& y, const std::string& f) { return errorOf(loadCalibrationRoutineConfig(y, f)); }},
      {"calibration/tcp.yaml", [](const YAML::Node&, const std::string& f) { return errorOf(loadTcpCalibration(f)); }},
      {"calibration/kinect_handeye.yaml",
       [](const YAML::Node&, const std::string& f) { return errorOf(loadMountCalibration(f, "kinect_handeye")); }},
      {"calibration/profilometer.yaml",
       [](const YAML::Node&, const std::string& f) { return errorOf(loadMountCalibration(f, "profilometer")); }},
  };
  return table;
}

TEST(ShippedConfig, EveryFileLoadsStrictly) {
  size_t checked = 0;
  for (const auto& entry : fs::recursive_directory_iterator(kConfigDir)) {
    if (entry.path().extension() != ".yaml") continue;
    const std::string relative = fs::relative(entry.path(), kConfigDir).string();
    const std::string file = entry.path().string();
    SCOPED_TRACE(relative);
    if (relative.rfind("scenes/", 0) == 0) {
      auto scene = loadSceneFile(file);
      EXPECT_TRUE(scene.ok()) << scene.error();
      if (scene.ok()) {
        EXPECT_TRUE(buildScene(*scene).ok());
      }
      ++checked;
      continue;
    }
    auto it = loaders().find(relative);
    ASSERT_NE(it, loaders().end()) << "config/" << relative << " has no loader in this test";
    auto yaml = loadYamlFile(file);
    ASSERT_TRUE(yaml.ok()) << yaml.error();
    EXPECT_EQ(it->second(*yaml, file), "");
    ++checked;
  }
  EXPECT_GE(checked, loaders().size() + 3);  // + the three shipped scenes
}

TEST(ShippedConfig, AMisspelledKeyInAShippedFileIsCaught) {
  // Take the real job.yaml, misspell one nested key: the loader must name it.
  auto yaml = loadYamlFile((kConfigDir / "job.yaml").string());
  ASSERT_TRUE(yaml.ok());
  YAML::Node job = YAML::Clone(*yaml);
  job["job"]["scanning"]["sped_mps"] = 0.2;
  auto config = loadProbeJobConfig(job, "job.yaml");
  ASSERT_FALSE(config.ok());
  EXPECT_NE(config.error().find("job.scanning.sped_mps"), std::string::npos) << config.error();
}

}  // namespace
}  // namespace leaf_probe
