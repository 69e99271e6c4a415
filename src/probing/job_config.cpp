#include "leaf_probe/probing/job_config.h"

#include <array>
#include <cmath>

#include "leaf_probe/common/yaml_config.h"

namespace leaf_probe {

namespace {

/// job.mapping: the chamber mapper and its imaging views (a malformed view stops the load at once).
Status readMapping(YamlReader& r, const std::string& file, ProbeJobConfig& c) {
  YamlReader mapping = r.child("mapping");
  readChamberMapperConfig(mapping, c.mapper);
  YAML::Node views = mapping.raw("views");
  if (!views || !views.IsSequence() || views.size() == 0) {
    mapping.fail("views", "expected a list of {eye_m: [x, y, z], target_m: [x, y, z]}");
  } else {
    for (size_t i = 0; i < views.size(); ++i) {
      YamlReader v(views[i], file, "job.mapping.views[" + std::to_string(i) + "]");
      ImagingView view;
      v.read("eye_m", view.eye_m);
      v.read("target_m", view.target_m);
      if ((view.target_m - view.eye_m).norm() < 0.1) v.fail("target_m", "must be at least 0.1 m from eye_m");
      if (auto status = v.finish(); !status) return Error{status.error()};
      c.views.push_back(view);
    }
  }
  return Status::Ok();
}

/// job.plant_separation.connectivity: the pot, stem and graph settings of the connectivity separation.
void readConnectivity(YamlReader& k, ConnectivitySeparationConfig& cc) {
  k.read("pot_slab_height_m", cc.pot_slab_height_m, 0.005, 0.5);
  k.read("pot_slab_step_m", cc.pot_slab_step_m, 0.002, 0.5);
  k.read("pot_search_height_m", cc.pot_search_height_m, 0.01, 1.5);
  k.read("min_pot_radius_m", cc.min_pot_radius_m, 0.01, 1.0);
  k.read("max_pot_radius_m", cc.max_pot_radius_m, 0.01, 1.0);
  if (cc.max_pot_radius_m < cc.min_pot_radius_m) k.fail("max_pot_radius_m", "must be at least min_pot_radius_m");
  k.read("pot_fit_tolerance_m", cc.pot_fit_tolerance_m, 0.0005, 0.05);
  k.read("min_pot_points", cc.min_pot_points, 3, 1000000);
  k.read("min_pot_arc_deg", cc.min_pot_arc_deg, 10.0, 360.0);
  k.read("pot_cluster_gap_m", cc.pot_cluster_gap_m, 0.001, 0.2);
  k.read("pot_overlap_m", cc.pot_overlap_m, 0.0, 0.5);
  k.read("pot_ransac_iterations", cc.pot_ransac_iterations, 10, 100000);
  k.read("rim_ring_width_m", cc.rim_ring_width_m, 0.001, 0.2);
  k.read("rim_density_fraction", cc.rim_density_fraction, 0.0, 1.0);
  k.read("rim_gap_m", cc.rim_gap_m, 0.005, 0.5);
  k.read("pot_top_margin_m", cc.pot_top_margin_m, 0.0, 0.1);
  k.read("stem_band_height_m", cc.stem_band_height_m, 0.005, 0.5);
  k.read("stem_search_radius_fraction", cc.stem_search_radius_fraction, 0.05, 1.0);
  k.read("stem_cluster_gap_m", cc.stem_cluster_gap_m, 0.001, 0.1);
  k.read("max_stem_width_m", cc.max_stem_width_m, 0.002, 0.3);
  k.read("min_stem_height_fraction", cc.min_stem_height_fraction, 0.0, 1.0);
  k.read("stem_base_slice_m", cc.stem_base_slice_m, 0.001, 0.5);
  k.read("max_stem_tilt_deg", cc.max_stem_tilt_deg, 0.0, 89.0);
  k.read("min_stem_points", cc.min_stem_points, 1, 100000);
  k.read("base_search_height_m", cc.base_search_height_m, 0.0, 1.0);
  k.read("graph_voxel_m", cc.graph_voxel_m, 0.001, 0.05);
  k.read("graph_neighbours", cc.graph_neighbours, 1, 100);
  k.read("max_edge_m", cc.max_edge_m, 0.001, 0.2);
  k.read("normal_neighbours", cc.normal_neighbours, 3, 200);
  k.read("off_surface_weight", cc.off_surface_weight, 0.0, 100.0);
  k.read("turn_weight", cc.turn_weight, 0.0, 1000.0);
  k.read("turn_window_m", cc.turn_window_m, 0.0, 0.5);
  k.read("max_geodesic_m", cc.max_geodesic_m, 0.01, 100.0);
}

/// job.plant_separation: the crop, the k-means settings and the method.
void readPlantSeparation(YamlReader& r, ProbeJobConfig& c) {
  YamlReader plants = r.child("plant_separation");
  plants.read("crop_min_m", c.plants.crop_min_m);
  plants.read("crop_max_m", c.plants.crop_max_m);
  plants.read("kmeans_attempts", c.plants.kmeans_attempts, 1, 100);
  plants.read("min_points_per_plant", c.plants.min_points_per_plant, 1, 1000000);
  plants.read("seed", c.plants.seed);
  plants.read("max_kmeans_points", c.plants.max_kmeans_points, 100, 10000000);
  plants.read("box_quantile", c.plants.box_quantile, 0.5, 1.0);
  plants.read("separation_gap_m", c.plants.separation_gap_m, 0.002, 0.5);
  plants.read("top_view", c.plants.top_view);
  std::string method = toString(c.separation.method);
  plants.readEnum("method", method, {"connectivity", "kmeans"});
  if (auto m = plantSeparationMethodFromString(method)) c.separation.method = *m;
  if (plants.has("connectivity")) {
    YamlReader k = plants.child("connectivity");
    readConnectivity(k, c.separation.connectivity);
  }
}

/// job.scanning: the sweeps, the profilometer's fan and the extra views.
void readScanning(YamlReader& r, ProbeJobConfig& c) {
  YamlReader scan = r.child("scanning");
  scan.read("canopy_range_m", c.scan_canopy_range_m, 0.155, 0.445);
  scan.read("max_canopy_range_m", c.scan_max_canopy_range_m, 0.155, 0.445);
  scan.read("raise_step_m", c.scan_raise_step_m, 0.005, 0.2);
  if (c.scan_max_canopy_range_m < c.scan_canopy_range_m) {
    scan.fail("max_canopy_range_m", "must be at least canopy_range_m (" + std::to_string(c.scan_canopy_range_m) + ")");
  }
  scan.read("speed_mps", c.scan_speed_mps, 0.001, 1.0);
  scan.read("max_line_spacing_m", c.scan_max_line_spacing_m, 1e-5, 0.01);
  scan.read("accel_mps2", c.scan_accel_mps2, 0.01, 10.0);
  scan.read("margin_m", c.scan_margin_m, 0.0, 0.5);
  scan.read("line_coverage_m", c.scan_line_coverage_m, 0.02, 0.24);
  scan.read("max_missing_fraction", c.scan_max_missing_fraction, 0.0, 1.0);
  scan.read("sweep_retries", c.scan_sweep_retries, 0, 10);
  scan.read("strict", c.scan_strict);
  scan.read("fusion_radius_m", c.fusion_radius_m, 0.001, 0.2);
  scan.read("unobserved_lattice_m", c.coverage.lattice_m, 0.002, 0.05);
  scan.read("unobserved_top_margin_m", c.coverage.top_margin_m, 0.0, 0.2);
  scan.read("shadow_depth_m", c.coverage.shadow_depth_m, 0.0, 1.0);
  YamlReader fan = scan.child("profilometer");
  fan.read("min_range_m", c.profilometer.min_range_m, 0.01, 2.0);
  fan.read("max_range_m", c.profilometer.max_range_m, 0.02, 3.0);
  fan.read("near_width_m", c.profilometer.near_width_m, 0.001, 2.0);
  fan.read("far_width_m", c.profilometer.far_width_m, 0.001, 2.0);
  if (c.profilometer.max_range_m <= c.profilometer.min_range_m) {
    fan.fail("max_range_m", "must be more than min_range_m (" + std::to_string(c.profilometer.min_range_m) + ")");
  }
  YamlReader extra = scan.child("extra_views");
  extra.read("budget_s", c.extra_views_budget_s, 0.0, 600.0);
  extra.read("tilt_deg", c.extra_view_tilt_deg, 0.0, 80.0);
  extra.read("lowering_m", c.extra_view_lowering_m, 0.0, 0.3);
  extra.read("min_area_m2", c.extra_view_min_area_m2, 0.0, 1.0);
  extra.read("seen_within_m", c.extra_view_seen_within_m, 0.001, 0.2);
  extra.read("voxel_m", c.extra_view_voxel_m, 0.002, 0.1);
  extra.read("reach_revisited_leaves", c.reach_revisited_leaves);
}

/// job.pose_search and job.clearance_m (read between them, as ever: the order of the errors stays).
void readPoseSearch(YamlReader& r, ProbeJobConfig& c) {
  YamlReader pose = r.child("pose_search");
  pose.read("rotation_step_deg", c.pose_search.rotation_step_deg, 1.0, 180.0);
  pose.read("tilt_azimuth_step_deg", c.pose_search.tilt_azimuth_step_deg, 1.0, 360.0);
  pose.read("approach_distance_m", c.pose_search.approach_distance_m, 0.0, 0.5);
  pose.read("approach_step_m", c.pose_search.approach_step_m, 0.0005, 0.05);
  pose.read("approach_extensions_m", c.approach_extensions_m);
  for (double e : c.approach_extensions_m) {
    if (!(e > 0.0 && e <= 0.5)) pose.fail("approach_extensions_m", "each extension must be in (0, 0.5] m");
  }
  r.read("clearance_m", c.clearance_m, 0.0, 0.05);
  pose.read("max_wrist_rotation_rad", c.pose_search.max_wrist_rotation_rad, 0.1, 2.0 * M_PI);
  pose.read("motion_time_weight_m_per_s", c.pose_search.motion_time_weight_m_per_s, 0.0, 100.0);
  pose.read("self_clearance_m", c.probe_self_clearance_m, 0.0, 0.05);
}

/// job.order* (the visit order) and job.motion (the joint limits, checked together).
void readOrderAndMotion(YamlReader& r, ProbeJobConfig& c) {
  std::string order = toString(c.order);
  r.readEnum("order", order, {"paper", "shortest"});
  if (auto kind = visitOrderFromString(order)) c.order = *kind;
  r.read("order_time_limit_ms", c.order_time_limit_ms, 0.0, 60000.0);
  r.read("order_tip_weight_s_per_m", c.order_tip_weight_s_per_m, 0.0, 100.0);
  r.read("order_choices_per_target", c.order_choices_per_target, 1, 100);
  r.read("order_choice_separation_rad", c.order_choice_separation_rad, 0.0, M_PI);
  r.read("order_candidates_per_target", c.order_candidates_per_target, 1, 100);
  r.read("long_move_m", c.long_move_m, 0.0, 100.0);
  YamlReader motion = r.child("motion");
  std::array<double, kNumJoints> speed, accel;
  for (int j = 0; j < kNumJoints; ++j) {
    speed[j] = c.motion.max_speed_rad_s[j];
    accel[j] = c.motion.max_acceleration_rad_s2[j];
  }
  motion.read("max_joint_speed_rad_s", speed);
  motion.read("max_joint_acceleration_rad_s2", accel);
  motion.read("dense_step_rad", c.motion.dense_step_rad, 0.0, 1.0);
  for (int j = 0; j < kNumJoints; ++j) {
    c.motion.max_speed_rad_s[j] = speed[j];
    c.motion.max_acceleration_rad_s2[j] = accel[j];
  }
  if (auto status = validateMotionLimits(c.motion); !status) motion.fail("max_joint_speed_rad_s", status.error());
}

}  // namespace

Result<ProbeJobConfig> loadProbeJobConfig(const YAML::Node& root, const std::string& file) {
  ProbeJobConfig c;
  YamlReader top(root, file, "");
  YamlReader r = top.child("job");
  r.read("num_plants", c.num_plants, 0, 64);
  r.read("probe", c.probe);
  r.read("max_candidates_per_segment", c.max_candidates_per_segment, 1, 1000);
  r.read("probes_per_segment", c.probes_per_segment, 1, 1000);
  r.read("poses_per_candidate", c.poses_per_candidate, 1, 100);
  if (auto status = readMapping(r, file, c); !status) return status.failure();
  readPlantSeparation(r, c);
  readScanning(r, c);
  readPoseSearch(r, c);
  readOrderAndMotion(r, c);
  if (auto status = top.finish(); !status) return Error{status.error()};
  return c;
}

}  // namespace leaf_probe
