# Simulated sensors (sim area). Units in key names.
kinect:
  width_px: 512
  height_px: 424
  horizontal_fov_deg: 70.0
  vertical_fov_deg: 60.0
  min_range_m: 0.5
  max_range_m: 4.5
  noise_sigma_near_m: 0.0015
  noise_sigma_far_m: 0.01
  flying_pixel_threshold_m: 0.04
  flying_pixel_probability: 0.6
  threads: 2
  seed: 1
profilometer:
  points_per_line: 800
  min_range_m: 0.155
  max_range_m: 0.445
  width_near_m: 0.110
  width_far_m: 0.240
  depth_noise_sigma_m: 0.000005
  camera_baseline_m: 0.06
  scan_rate_hz: 2000.0
  start_delay_s: 0.0
  jitter_sigma_s: 0.0
  seed: 1
# The simulated world's truth (never read by the pipeline, which believes config/calibration/*.yaml): the true
# mounts on the flange, a few mm and tenths of a degree off the URDF's CAD values, and the hardware's error sources.
world:
  tip_in_flange_m: [0.0884, 0.0249, 0.2513]       # CAD (URDF) 0.0866, 0.0268, 0.2485
  T_flange_kinect: {xyz_m: [-0.0868, 0.0027, 0.0731], rpy_deg: [0.45, -0.35, 0.6]}          # CAD -0.09 0 0.07, 0 0 0
  T_flange_profilometer: {xyz_m: [0.0786, -0.0023, 0.0912], rpy_deg: [0.3, -0.25, -90.4]}  # CAD 0.076 0 0.094, 0 0 -90
  encoder_offset_rad: [6.0e-5, -5.0e-5, 4.0e-5, -6.0e-5, 7.0e-5, -3.0e-5]  # reported = true + offset + noise
  encoder_noise_rad: 2.0e-5
  controller_accel_mps2: 0.8          # the controller's own Cartesian acceleration (the job assumes its scan_accel)
  controller_blend_s: 0.04            # speed changes blended over this (jerk limitation)
  profilometer_start_delay_s: 0.004   # first line this long after the motion starts
  profilometer_jitter_s: 0.0002       # per line
  profilometer_dropout_probability: 0.0  # chance that a sweep loses a burst of lines (the job re-sweeps)
  profilometer_dropout_fraction: 0.2  # the burst's share of the sweep's lines
  kinect_depth_bias_m: 0.004          # time-of-flight offset
  tcp_touch_sigma_m: 0.0001           # operator's alignment error when teaching the TCP poses
  day: 0                              # days after the scene's day: plants grow, pots are turned and moved (0 = as written)
  pot_turn_deg: 30.0                  # between two days a pot turns by up to this about its axis
  pot_shift_m: 0.01                   # and stands up to this far off its place in the scene
  seed: 7
