// The paper's accuracy test (probing/accuracy_test.h) against the simulated chamber: for every orientation and
// repeat the block is placed in the world (nominal pose plus the operator's placement error, config/accuracy.yaml
// `placement`), the routine scans and probes it through the job's seam, and the world's truth (true face, true
// tip) scores it. The pipeline believes its calibration files; the world is config/sim.yaml's `world` section.
// Optionally a table "error with each source alone": the world's error sources switched on one at a time (TCP,
// Kinect mount, profilometer mount, profilometer start delay and jitter, the controller's own sweep profile,
// encoders), each with the pipeline believing its calibration and believing the CAD values.
#pragma once

#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "leaf_probe/common/package_paths.h"
#include "leaf_probe/probing/accuracy_test.h"
#include "leaf_probe/sim/scene.h"
#include "leaf_probe/sim/world.h"

namespace leaf_probe {

/// How the simulated operator places the block (world side; the routine never reads it).
struct AccuracyPlacementConfig {
  double position_sigma_m = 0.002;  ///< per axis
  double angle_sigma_deg = 0.5;     ///< about a random axis
  unsigned seed = 3;
};
Result<AccuracyPlacementConfig> loadAccuracyPlacementConfig(const YAML::Node& node, const std::string& file);

/// The face as the simulated operator placed it: `nominal` turned about a random axis by N(0, angle_sigma_deg) and
/// shifted by N(0, position_sigma_m) per axis (draws from `rng`). World side: the routine never calls it.
Isometry placeFace(const Isometry& nominal, const AccuracyPlacementConfig& placement, std::mt19937& rng);
/// The block (scene `blocks` entry, named `name`) whose +z face is `T_face` (origin at the face centroid).
BlockConfig accuracyBlock(const AccuracyTestConfig& config, const Isometry& T_face,
                          const std::string& name = "calibration_block");
/// The true face of a block: its +z side as buildScene places it (centroid and outward normal).
FaceTruth blockFaceTruth(const BlockConfig& block);

struct SimulatedAccuracyOptions {
  std::string config_dir = configDir();
  std::string out;  ///< results folder (required; must not hold an earlier run)
  /// The calibration files the pipeline believes; empty = <config_dir>/calibration; "cad": the URDF's values.
  std::string calibration_dir;
  std::optional<int> roadmap_nodes;
  /// How sweep lines are placed: speed_profile (paper Eq. 1) or measured_poses; empty = perception.yaml.
  std::string placement;
  std::optional<int> repeats;                     ///< unset: accuracy.yaml
  std::vector<AccuracyOrientation> orientations;  ///< empty: accuracy.yaml
  std::function<void(WorldConfig&)> world_overrides;
  std::function<void(const std::string&)> progress;
  bool sources = false;                                   ///< also the table of each error source alone
  int sources_repeats = 1;                                ///< repeats per orientation in that table
  std::vector<AccuracyOrientation> sources_orientations;  ///< orientations of that table; empty: the test's
};

struct ErrorSourceRow {
  std::string source;
  AccuracyReport calibrated;  ///< the pipeline believes its calibration for this source
  AccuracyReport cad;         ///< the pipeline believes the CAD values
};

struct SimulatedAccuracyResult {
  AccuracyReport report;
  std::vector<ErrorSourceRow> sources;
  std::string table;          ///< formatAccuracyTable
  std::string sources_table;  ///< empty unless options.sources
  std::string json;           ///< accuracy.json as written
};

/// Writes accuracy.json, accuracy.txt and job.log into options.out. An unreachable orientation is one item with
/// its reason; the rest still runs. Fails only for bad configuration or an unwritable folder.
Result<SimulatedAccuracyResult> runSimulatedAccuracy(const SimulatedAccuracyOptions& options);

/// The "error with each source alone" table.
std::string formatErrorSourceTable(const std::vector<ErrorSourceRow>& rows);

}  // namespace leaf_probe
