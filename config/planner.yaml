# PRMCE planner (loader: include/leaf_probe/planning/planner_config.h, docs/planner.md). The roadmap's per-joint
# sampling ranges come from config/robot.yaml (robot.sampling_lower_rad / sampling_upper_rad).
planner:
  # Built by: build/bin/build_roadmap --config config/planner.yaml --robot config/robot.yaml --out <roadmap_file>
  # Relative to this file's directory.
  roadmap_file: ../build/roadmaps/prmce_roadmap.bin
  # Probe tip in the flange frame (paper TCP calibration), only for tool-travel statistics, m.
  tool_point_in_flange_m: [0.0866, 0.0268, 0.2485]
  # Occupancy grid over the chamber interior, base_link, m. Obstacle points outside are counted and reported.
  grid:
    min_m: [0.35, -0.90, -0.55]
    max_m: [1.35, 0.90, 1.01]
    cell_size_m: 0.04
  # Swept-volume sampling: no box point moves more than max_sample_motion_m between samples; each box is grown by
  # half its motion so the volume is conservative. Then up to max_extra_bisections halvings while cells appear.
  swept_volume:
    max_sample_motion_m: 0.03
    max_extra_bisections: 0
    # Self-collision along edges is sampled finer (boxes grown by half this motion; cheap compared with voxels).
    self_collision_motion_m: 0.01
  roadmap:
    nodes: 5000
    neighbours: 20
    seed: 1
    threads: 2
    max_attempts_per_node: 1000
  online:
    # k-NN roadmap nodes the start and the goal get (unchecked) edges to; only those on A*'s path are checked.
    connect_neighbours: 20
    # After the paper's shortcut rule: corner-cutting passes (0 = the paper's smoothing only). 1 since 2026-12
    # (session 5): a second pass cost ~10 % of the CPU p95 for 1.6 % shorter tool paths (docs/planner.md).
    corner_cutting_passes: 1
    # Extension: joins each waypoint to the farthest later one with a free straight segment (fewer stops: the
    # driver moves waypoint to waypoint from rest to rest); runs before corner cutting (so corners are cut on the
    # fewest waypoints) and as the last pass.
    farthest_shortcut: true
    # With farthest_shortcut: also run the paper's shortcut rule (n^i -> n^{i+2}) first. Off since 2026-12
    # (session 6): from the far end one free check removes what the paper's rule removes one check at a time, so
    # the slow queries' smoothing costs less (docs/planner.md); true restores the paper's rule before it.
    paper_shortcut_rule: false
    # Extension: retreat waypoints lifting the probe tip by these heights when an end cannot be connected, m
    # ([] = off).
    escape_lifts_m: [0.05, 0.10, 0.20]
    # Verdicts of online segment checks kept while the cells they depend on are unchanged (0 = off).
    segment_cache_entries: 20000
