# Perception parameters (docs/perception.md). Units are in the key names.

# Profilometer sweep assembly (paper Eq. 1 and 2).
sweep_assembly:
  scan_rate_hz: 2000.0            # Keyence LJ-V7300 at its maximum rate
  stamps: acquisition             # acquisition (the line's stamp is when it was taken) | arrival (the driver stamps
                                  # it on receipt, keyence_experimental): re-timed from arrival order and the
                                  # measured period; calibrate the time offset through that driver (docs/driver.md)
  placement: measured_poses       # speed_profile (paper Eq. 1) | measured_poses (flange poses at each stamp): the
                                  # ROS transport always asks for measured_poses; the controller's own sweep profile
                                  # puts Eq. 1 ~2 mm off along the sweep (scripts/accuracy, docs/probing.md)
  min_range_m: 0.155              # valid depth window along the scanner's optical z
  max_range_m: 0.445
  voxel_size_m: 0.001             # paper: 1 mm VoxelGrid
  max_gap_periods: 1.5            # stamp / line-index gaps beyond this many periods are reported as missing lines
  max_pose_extrapolation_s: 0.005 # measured_poses: lines this far outside the pose interval are dropped
  coverage_gap_m: 0.002           # placed lines farther apart than this leave the space between them unobserved
  T_flange_scanner:               # paper's hand-eye calibration; the node takes tf (URDF) when available
    translation_m: [0.076, 0.0, 0.094]
    rpy_rad: [0.0, 0.0, -1.5707963267948966]

# Leaf segmentation and probing candidates (paper Tables 2 and 3).
leaf_segmentation:
  voxel_size_m: 0.001             # point spacing to work at; set to the scan resolution (1..3 mm)
  normal_neighbours: 9            # PCA normal estimation (the point and its 3 x 3 ring at 1 mm)
  exact_neighbours: false         # true: exact kNN (as a kd-tree); false: nearest within the 26 adjacent voxels
  normal_up: [0.0, 0.0, 1.0]      # normals are oriented towards the sensor, which looks down
  rg_neighbours: 6                # Table 2
  rg_residual_threshold_m: 0.01   # Table 2
  rg_smoothness_deg: 7.0          # Table 2
  rg_curvature_threshold: 1.0     # PCL default (curvature test on, non-limiting)
  rg_min_cluster_points_at_1mm: 1000   # Table 2; scaled by (1 mm / voxel_size_m)^2
  rg_max_cluster_points_at_1mm: 40000  # 4 dm^2; scaled by (1 mm / voxel_size_m)^2. Table 2's 10000 (1 dm^2) fits
                                       # its artificial leaves; leaves that grow over a study's weeks pass it (a
                                       # grown mock-up leaf had 10,224 points on day 2 and was dropped whole)
  segment_box_min_m: [-1000.0, -1000.0, -1000.0]  # optional position filter on segment centroids (base_link);
  segment_box_max_m: [1000.0, 1000.0, 1000.0]     # off: pot rims, stems and soil are rejected by their shape
  sv_voxel_resolution_m: 0.001    # Table 3 (keep equal to voxel_size_m)
  sv_seed_resolution_m: 0.02      # Table 3
  sv_spatial_importance: 0.5      # Table 3
  sv_normal_importance: 1.0       # Table 3
  sv_color_importance: 0.0        # no colour in profilometer clouds
  sv_use_single_camera_transform: false  # base_link data, not a single camera's view
  sv_min_points: 30               # smaller supervoxels give unreliable plane fits
  max_plane_rms_m: 0.0005         # paper: candidates need a plane-fit RMS below 0.5 mm
  threads: 0                      # 0 = all cores
  max_extent_m: 20.0              # scale check: a larger cloud is taken for millimetres
  max_median_spacing_m: 0.05      # scale check: coarser spacing is taken for millimetres
  probe_footprint_m: 0.006        # probe footprint diameter (config/probes.yaml footprint_diameter_m of job.yaml's raman_6mm)
  patch_margin_m: 0.001           # the flat patch has radius footprint / 2 + margin (4 mm), inside the leaf
  max_patch_curvature_per_m: 60.0 # larger principal curvature over the patch: a tube (stem, petiole, rim, stake)
  max_normal_tilt_deg: 75.0       # patch normal within this angle of normal_up (the probe comes from above)
  reject_narrow_segments: true    # segments narrower than the patch diameter are rejected
  soil_clearance_m: 0.015         # segments less than this above the soil found in the cloud are rejected
  auto_resolution: false          # true: voxel, neighbours, supervoxel sizes, RMS limit from the data's spacing/noise
  noise_rms_factor: 1.5           # auto_resolution: RMS limit >= this x the measured noise
  edge_neighbours: 0              # edge test over >= this many nearest points (0: a 2.5-voxel radius)
  curvature_noise_z: 0.0          # curvature limits are exceeded only by more than z standard errors of the fit
  organ_radius_m: 0.0             # organ-scale shape test radius (0: off)
  max_organ_curvature_per_m: 40.0 # organ scale: tubes (stems, sheaths, stakes, rims) up to 2.5 cm radius exceed it
  project_target_to_patch: false  # true: the target is the chosen point's foot on the fitted patch plane
  presets:                        # overrides of the keys above: segment_leaves --preset NAME
    coarse:                       # photogrammetry, phone and depth-camera scans (2..3 mm spacing, 0.3..1.5 mm noise);
                                  # --auto picks it when 1.5 x the measured noise exceeds max_plane_rms_m
      auto_resolution: true
      rg_min_cluster_points_at_1mm: 500     # 5 cm^2: holes and noise split real leaves
      rg_max_cluster_points_at_1mm: 60000   # 6 dm^2: real blades are larger than Table 2's artificial leaves
      edge_neighbours: 16         # irregular, uneven sampling: gaps inside a surface are not edges
      curvature_noise_z: 2.0      # a quadric over ~20 noisy points bends by the noise alone
      organ_radius_m: 0.015       # stems, sheaths and stakes are round at this scale, blades are not
      project_target_to_patch: true  # a single noisy sample is a noise sigma off the leaf
