// Probe specifications: the pose an instrument needs relative to the leaf (config/probes.yaml).
// e.g. a Raman probe at 90 deg and 6 or 15 mm (lens focal length), a MINI-PAM-II leaf clip at 60 deg and 8 mm.
#pragma once

#include <yaml-cpp/yaml.h>

#include <map>
#include <string>

#include "leaf_probe/common/result.h"

namespace leaf_probe {

struct ProbeSpec {
  /// Angle between the probe axis and the leaf plane: 90 = perpendicular.
  double approach_angle_deg = 90.0;
  /// Distance from the probe tip to the leaf point, measured along the probe axis.
  double standoff_m = 0.006;
  /// How long the instrument measures once the probe is in place.
  double dwell_s = 1.0;
  /// Diameter of the leaf area the instrument covers (lens spot, clip window); the leaf segmenter needs a flat
  /// patch this large plus a margin (LeafSegmenterConfig::probe_footprint_m).
  double footprint_diameter_m = 0.006;
};

/// Reads `probes: {name: {approach_angle_deg, standoff_m, dwell_s, footprint_diameter_m}, ...}`; fails on unknown keys
/// or bad ranges.
Result<std::map<std::string, ProbeSpec>> loadProbeSpecs(const YAML::Node& root, const std::string& file);

}  // namespace leaf_probe
