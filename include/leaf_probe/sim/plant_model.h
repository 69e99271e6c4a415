// Procedural plants: a stem (tube) with leaves (curved, cupped and twisted parametric sheets), one label per leaf
// and per stem. Each species is a small parameter set; a seed draws the individual plant (deterministic).
//
// Plants grow: the same seed gives the same leaves at every age (`PlantSpec::age_days`). The stem puts out one leaf
// node per plastochron at its top; each leaf grows in length and width by its own daily rate (10-25 %) for a few
// days after it emerges and then stops (saturates), and tilts by a few degrees meanwhile. At the species' reference
// age (referenceAgeDays, the default) a plant is exactly the shape it had before plants grew; a leaf keeps its
// index (label `plantP/leafL`) at every age, and a new leaf takes the next one.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "leaf_probe/common/result.h"
#include "leaf_probe/sim/mesh.h"

namespace leaf_probe {

/// Shape of one leaf (or leaflet), in metres and radians.
struct LeafShape {
  double length_m = 0.13;
  double width_m = 0.03;
  double base_elevation_rad = 0.6;  // angle of the midrib above horizontal where it leaves the stem
  double bend_rad_per_m = 4.0;      // midrib curvature, positive droops toward the tip
  double cup = 0.2;                 // cross-section curl: edge lift as a fraction of the half width
  double twist_rad = 0.0;           // rotation of the cross-section about the midrib from base to tip
  double width_exponent = 0.7;      // width profile sin(pi u)^e; smaller = broader
  double tip_position = 0.5;        // where along the leaf (0..1) it is widest
};

/// Known species models: "artificial" (the paper's mock-up plants), "soybean" (trifoliate), "maize" (strap leaves).
const std::vector<std::string>& knownSpecies();

struct PlantSpec {
  std::string species = "artificial";
  unsigned seed = 1;
  double height_m = 0.0;  // 0 = species default
  /// Age of the plant; unset = the species' reference age (referenceAgeDays): the shape of the shipped scenes.
  std::optional<double> age_days;
  // Individual variation beyond the species model (tests and scenes of other cultivars); 1 / 0 = the model's own.
  double leaf_length_scale = 1.0;  ///< multiplies every drawn leaf length
  double leaf_width_scale = 1.0;   ///< multiplies every drawn leaf width
  double droop_scale = 1.0;        ///< multiplies every drawn midrib curvature (bend_rad_per_m)
  int leaf_count = 0;              ///< leaf nodes at the reference age (soybean: trifoliate nodes); 0 = drawn
};

/// Reference age of a species' plants, days: the age the species model's drawn shape stands for.
double referenceAgeDays(const std::string& species);

/// Growth model constants (documented in docs/sim.md).
struct GrowthModel {
  static constexpr double kPlastochronDays = 1.5;       ///< days between two leaf nodes appearing at the stem top
  static constexpr double kLeafGrowthDays = 4.0;        ///< a leaf grows for this long after it emerges
  static constexpr double kMinDailyGrowth = 0.10;       ///< per-leaf daily growth of length and width, drawn in
  static constexpr double kMaxDailyGrowth = 0.25;       ///<   [min, max] from the seed and the leaf index
  static constexpr double kMaxTiltRateDegPerDay = 2.5;  ///< elevation change per day while the leaf grows
  static constexpr double kSwayAmplitudeDeg = 1.5;      ///< slow elevation sway of every leaf (any age)
  static constexpr double kSwayPeriodDays = 5.0;
};

/// The plant's surfaces in the plant frame (z up, origin on the soil surface at the stem), labels appended to
/// `labels` with the given plant index.
struct PlantMesh {
  TriangleMesh mesh;
  int leaf_count = 0;
};

Result<PlantMesh> generatePlant(const PlantSpec& spec, int plant_index, const Isometry& T_base_plant,
                                std::vector<SurfaceLabel>& labels);

/// One leaf sheet (rows along the midrib, cols across), starting at `origin` heading along azimuth `azimuth_rad`.
std::vector<Eigen::Vector3f> leafSurface(const LeafShape& shape, const Eigen::Vector3d& origin, double azimuth_rad,
                                         int rows, int cols);

}  // namespace leaf_probe
