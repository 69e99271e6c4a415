#include "leaf_probe/probing/probe_spec.h"

#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {

namespace {
constexpr double kMinApproachAngleDeg = 30.0;  // flatter than this the probe body would touch the leaf
constexpr double kMaxStandoffM = 0.1;
constexpr double kMaxDwellS = 600.0;
constexpr double kMaxFootprintM = 0.2;
}  // namespace

Result<std::map<std::string, ProbeSpec>> loadProbeSpecs(const YAML::Node& root, const std::string& file) {
  YamlReader top(root, file, "");
  YAML::Node probes = top.raw("probes");
  std::map<std::string, ProbeSpec> specs;
  if (!probes || !probes.IsMap() || probes.size() == 0) {
    top.fail("probes", "expected a map of probe name -> {approach_angle_deg, standoff_m, dwell_s}");
  } else {
    YamlReader list = top.child("probes");
    for (const auto& kv : probes) {
      const std::string name = kv.first.as<std::string>();
      ProbeSpec spec;
      YamlReader r = list.child(name);
      r.read("approach_angle_deg", spec.approach_angle_deg, kMinApproachAngleDeg, 90.0);
      r.read("standoff_m", spec.standoff_m, 0.0, kMaxStandoffM);
      r.read("dwell_s", spec.dwell_s, 0.0, kMaxDwellS);
      r.read("footprint_diameter_m", spec.footprint_diameter_m, 0.0, kMaxFootprintM);
      specs[name] = spec;
    }
  }
  if (auto status = top.finish(); !status) return Error{status.error()};
  return specs;
}

}  // namespace leaf_probe
