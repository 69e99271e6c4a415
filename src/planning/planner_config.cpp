#include "leaf_probe/planning/planner_config.h"

#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {

Result<PlannerConfig> loadPlannerConfig(const YAML::Node& root, const std::string& file) {
  PlannerConfig c;
  YamlReader top(root, file, "");
  YamlReader r = top.child("planner");
  r.read("roadmap_file", c.roadmap_file);
  std::array<double, 3> tool{c.tool_point_in_flange_m.x(), c.tool_point_in_flange_m.y(), c.tool_point_in_flange_m.z()};
  r.read("tool_point_in_flange_m", tool);
  c.tool_point_in_flange_m = Eigen::Vector3d(tool[0], tool[1], tool[2]);

  // Sections are optional (defaults apply); child readers are only made for sections that are present.
  if (r.has("grid")) {
    YamlReader g = r.child("grid");
    g.read("min_m", c.roadmap.grid.min_m);
    g.read("max_m", c.roadmap.grid.max_m);
    g.read("cell_size_m", c.roadmap.grid.cell_size_m, 0.005, 0.5);
    if (Status grid = validateGridConfig(c.roadmap.grid); !grid) g.fail("min_m", grid.error());
  }
  if (r.has("swept_volume")) {
    YamlReader s = r.child("swept_volume");
    s.read("max_sample_motion_m", c.roadmap.swept.max_sample_motion_m, 0.001, 0.5);
    s.read("max_extra_bisections", c.roadmap.swept.max_extra_bisections, 0, 8);
    s.read("self_collision_motion_m", c.roadmap.swept.self_collision_motion_m, 0.001, 0.5);
  }
  if (r.has("roadmap")) {
    YamlReader b = r.child("roadmap");
    b.read("nodes", c.roadmap.nodes, 2, 1000000);
    b.read("neighbours", c.roadmap.neighbours, 1, 200);
    int seed = static_cast<int>(c.roadmap.seed);
    b.read("seed", seed, 0, 2147483647);
    c.roadmap.seed = static_cast<uint64_t>(seed);
    b.read("threads", c.roadmap.threads, 1, 64);
    b.read("max_attempts_per_node", c.roadmap.max_attempts_per_node, 1, 1000000);
  }
  if (r.has("online")) {
    YamlReader o = r.child("online");
    o.read("connect_neighbours", c.online.connect_neighbours, 1, 1000);
    o.read("corner_cutting_passes", c.online.corner_cutting_passes, 0, 10);
    o.read("farthest_shortcut", c.online.farthest_shortcut);
    o.read("paper_shortcut_rule", c.online.paper_shortcut_rule);
    o.read("escape_lifts_m", c.online.escape_lifts_m);
    o.read("segment_cache_entries", c.online.segment_cache_entries, 0, 10000000);
    for (double h : c.online.escape_lifts_m) {
      if (!(h > 0.0 && h <= 0.5)) o.fail("escape_lifts_m", "every lift must lie in (0, 0.5] m");
    }
  }
  if (c.roadmap_file.empty()) r.fail("roadmap_file", "must name a file");
  c.online.tool_point_in_flange_m = c.tool_point_in_flange_m;
  if (Status st = top.finish(); !st) return Error{st.error()};
  if (c.roadmap_file.front() != '/') {
    const size_t slash = file.find_last_of('/');
    c.roadmap_file = (slash == std::string::npos ? std::string(".") : file.substr(0, slash)) + "/" + c.roadmap_file;
  }
  return c;
}

Result<PlannerConfig> loadPlannerConfigFile(const std::string& file) {
  Result<YAML::Node> root = loadYamlFile(file);
  if (!root) return Error{root.error()};
  return loadPlannerConfig(*root, file);
}

}  // namespace leaf_probe
