# A probing job (loader: include/leaf_probe/probing/probe_job.h). Units are in the key names; base_link frame.
job:
  num_plants: 4                    # the user's plant count (--plants): k of k-means (paper); connectivity counts the
                                   # pots and reports a different count (0 = not given: connectivity only)
  probe: raman_6mm                 # a name from config/probes.yaml
  probes_per_segment: 1            # successful probes wanted per leaf segment
  max_candidates_per_segment: 8    # candidates tried on one segment before moving on
  poses_per_candidate: 4           # best-ranked collision-free probing poses tried with the planner per candidate
  clearance_m: 0.003               # exact tests keep the robot this far from every mapped or scanned point
  order: shortest                  # visit order: paper (plant by plant, segment by segment) or shortest (tour by
                                   # joint motion time between the targets' probing poses, docs/probing.md)
  order_time_limit_ms: 200         # the tour search is anytime: the best tour found by then is used
  order_tip_weight_s_per_m: 2.0    # tour cost = joint motion time + this x the distance between the leaf points
  order_choices_per_target: 6      # shortest: distinct probing poses per target the tour chooses from (1 = greedy)
  order_choice_separation_rad: 0.3 # ... each differs from the others by more than this in some joint
  order_candidates_per_target: 1   # ... of this many candidates (1: the one the paper's order probes first)
  long_move_m: 1.0                 # probe moves with more tool travel are flagged in probe_attempts.csv (long_move)
  motion:                          # the pipeline's estimate of move durations (synchronised trapezoid per joint)
    max_joint_speed_rad_s: [2.094, 2.094, 3.142, 3.142, 3.142, 3.142]   # UR10: 120 / 180 deg/s
    max_joint_acceleration_rad_s2: [15.0, 15.0, 15.0, 15.0, 15.0, 15.0]
    dense_step_rad: 0.05           # paths with smaller steps (straight approaches) are followed as one motion

  mapping:
    voxel_size_m: 0.002            # paper: 2 mm VoxelGrid whenever a view is merged
    self_filter_margin_m: 0.03     # drop points this close to the robot, mobile base and chamber walls (in the model)
    depth_filter:
      min_range_m: 0.5             # Kinect V2 working range
      max_range_m: 4.5
      max_neighbour_difference_m: 0.02   # flying pixels: max depth difference in the 3x3 window
    octomap:                       # views fused from the camera origin: space seen free clears what was there
      resolution_m: 0.02           # ~ Kinect depth noise at 1.3 m; 1 cm costs ~10x more
      hit_probability: 0.7
      miss_probability: 0.35       # a cell hit once is cleared by two later views that see through it
      clamping_min_probability: 0.1192
      clamping_max_probability: 0.971
      occupancy_threshold: 0.5
      max_range_m: 4.5
    # Kinect imaging poses: the camera at eye_m looking at target_m (paper: three views, ~1.3 m from the plants).
    views:
      - {eye_m: [0.45, -0.30, 0.70], target_m: [0.85, -0.25, -0.30]}
      - {eye_m: [0.45, 0.00, 0.75], target_m: [0.85, 0.00, -0.30]}
      - {eye_m: [0.45, 0.30, 0.70], target_m: [0.85, 0.25, -0.30]}

  plant_separation:
    crop_min_m: [0.42, -0.87, -0.52]   # chamber interior, clear of the walls, floor and mobile base (to x 0.40)
    crop_max_m: [1.32, 0.87, 0.60]
    kmeans_attempts: 5
    min_points_per_plant: 30
    max_kmeans_points: 20000           # k-means on a random subsample; all points then join the nearest centre
    box_quantile: 0.995                # boxes span this central fraction of their cluster per axis
    separation_gap_m: 0.03             # cross-check of num_plants: groups this far apart from above are plants
    seed: 1
    top_view: true                     # k-means on (x, y): a plant is a column seen from above; false = the
                                       # paper's XYZ (cuts a tall plant or pot next to short ones into top/bottom)
    method: kmeans                     # kmeans (paper: k = num_plants, one top-view cell per plant) or connectivity
                                       # (pots found near the floor, each canopy point to the stem it joins along
                                       # the cloud, unjoined points unassigned; docs/perception.md)
    connectivity:                      # method connectivity (defaults: perception/plant_separation.h)
      pot_slab_height_m: 0.04          # pots: RANSAC circles in slabs this tall, every pot_slab_step_m from the
      pot_slab_step_m: 0.02            # crop box's bottom up to pot_search_height_m (walls, rims, soil discs)
      pot_search_height_m: 0.25
      min_pot_radius_m: 0.05
      max_pot_radius_m: 0.20
      min_pot_arc_deg: 150             # a circle's inliers must cover this much of it (5 deg bins)
      stem_band_height_m: 0.04         # stems: narrow clusters in this band above the rim, near the pot's axis
      graph_voxel_m: 0.005             # canopy graph: voxel grid, edges up to max_edge_m (a wider gap separates)
      max_edge_m: 0.015
      off_surface_weight: 4.0          # edge cost = length + this x its part along the surface normals
      turn_weight: 12.0                # ... + this x length x (1 - cos) of its turn from the path's direction
      max_geodesic_m: 1.5              # further from every stem along the cloud: unassigned

  scanning:
    canopy_range_m: 0.25           # profilometer range to the canopy top under each pass (the highest map points
                                   # under the strip its line covers; valid 0.155..0.445 m)
    max_canopy_range_m: 0.37       # a blocked sweep (arm or sensing unit would touch the map, no IK, no path) is
                                   # raised up to this range; higher, the canopy leaves the useful depth: an error
    raise_step_m: 0.03             # ... in steps of this
    speed_mps: 0.1                 # paper: 0.1 m/s at 2000 Hz
    max_line_spacing_m: 0.0005     # lines at most this far apart: a driver that delivers fewer lines (keyence_
                                   # experimental polls at 200 Hz..1 kHz) gets slower sweeps from the first one
    accel_mps2: 0.5
    margin_m: 0.03                 # sweeps start and end this far beyond the plant box
    line_coverage_m: 0.14          # usable line width near the canopy; wider plants get more passes
    max_missing_fraction: 0.02     # a pass whose placed lines leave more of its length than this unobserved is swept
    sweep_retries: 2               # again, up to this many times; the lines of all its sweeps are kept
    strict: false                  # true (or probe_job --strict): a scan still degraded after the retries stops
                                   # the job (arm home) instead of probing a map with filled-in gaps
    fusion_radius_m: 0.015         # Kinect points observed by a line, with a scanned point this close, are replaced
    unobserved_lattice_m: 0.008    # space no line observed (after the retries) is filled with obstacle points this
    unobserved_top_margin_m: 0.02  # far apart, up to this far above the Kinect's highest point over it
    shadow_depth_m: 0.30           # behind a scanned surface along the line's rays, up to this far, space no ray
                                   # passed through, nor the Kinect's rays (its OctoMap), is unknown and filled the same
                                   # way (0: unseen is free, the paper)
    profilometer:                  # its field of view as the pipeline believes it (Keyence LJ-V7300 data sheet)
      min_range_m: 0.155
      max_range_m: 0.445
      near_width_m: 0.110          # line width at min_range_m
      far_width_m: 0.240           # ... and at max_range_m
    extra_views:                   # after a plant's top passes: sweeps that see what they did not (docs/perception.md)
      budget_s: 0.0                # robot motion per plant for them (0 = off: the top passes only, the paper's scan;
                                   # 20 on the mock-up: more segments, fewer leaves re-probed on later days; on
                                   # layered_six_plants +18 points of leaves with a candidate, docs)
      tilt_deg: 30.0               # candidates: each pass tilted this far either way about its sweep direction ...
      lowering_m: 0.08             # ... and lowered this much (a leaf deeper than the line's range under a tall canopy)
      min_area_m2: 0.0005          # a sweep must be predicted to see at least this much map area the scan has not
                                   # seen, or space no sensor saw (the lines' shadows the Kinect did not see through)
      seen_within_m: 0.03          # a map point with a scan point this close counts as seen
      voxel_m: 0.01                # the grid of that prediction (rays through the line's fan)
      reach_revisited_leaves: true # revisit days (a study): a pass under which a leaf probed last time now lies beyond
                                   # the line's range (the canopy grew over it) is swept again up to lowering_m lower

  pose_search:
    rotation_step_deg: 10.0        # paper: candidates rotate about the probe axis in 10 deg steps
    tilt_azimuth_step_deg: 30.0    # oblique probes: lean directions tried
    approach_distance_m: 0.15      # the planner plans to the tip backed off this far along the probe axis
    approach_step_m: 0.005         # the straight final approach is checked every 5 mm
    approach_extensions_m: [0.10, 0.20]  # no plan to the approach pose (it sits in the planner's occupied cells
                                   # among leaves): the approach backed off this much further, checked exactly
    max_wrist_rotation_rad: 3.1416 # the last joint turns at most this far per move (sensor cables)
    self_clearance_m: 0.001        # probing poses and approaches keep the links and the sensing unit this far apart
                                   # (the true unit stands within the calibration's residual; sweeps: robot.yaml)
    motion_time_weight_m_per_s: 0.5  # continuity: ranking adds this x the joint motion time from where the arm is
