# The guided calibration routines on the robot (calibration_routine ~mode driver, launch/calibrate.launch;
# docs/calibration.md). The fixture is where the lab put the calibration objects, in base_link, metres: the
# routine aims at them with the URDF's CAD mounts and keeps the arm clear of them (every pose and move is checked
# against the arm model and the chamber parts of robot.yaml and these surfaces). launch/sim_calibrate.launch puts
# the same fixture into the simulated world. Measure the positions to a centimetre or so; the calibrations do not
# use them beyond aiming, the collision check and picking each plate's points.
fixture:
  chessboard:                        # 9 x 6 inner corners, 40 mm squares, printed flat on a rigid board
    inner_cols: 9
    inner_rows: 6
    square_m: 0.04
    origin_m: [0.85, -0.15, -0.45]   # the inner corner (0, 0): the black square diagonal to it is outside
    normal: [-0.6, 0.0, 1.0]         # the printed side faces the robot and up
    x_axis: [0.0, -1.0, 0.0]         # along the inner columns
  plates:                            # flat plates (planar constraints), at least 3, normals spanning 3D
    size_m: 0.22
    centres_m: [[0.80, 0.25, -0.40], [0.80, 0.55, -0.40], [1.10, 0.25, -0.40], [1.10, 0.55, -0.40],
                [0.55, 0.40, -0.40]]
    normals: [[0.0, 0.0, 1.0], [-0.423, 0.0, 0.906], [0.0, 0.423, 0.906], [0.0, -0.423, 0.906],
              [0.423, 0.0, 0.906]]
  tcp_point_m: [0.60, 0.0, -0.25]    # the tip of the TCP calibration post
routine:
  handeye_poses: 15                  # the best-conditioned 15 of the reachable candidate views
  handeye_candidates: 300
  handeye_min_distance_m: 0.55
  handeye_max_distance_m: 0.90
  handeye_min_tilt_deg: 5.0
  handeye_max_tilt_deg: 40.0
  handeye_max_spin_deg: 60.0
  lines_per_plate: 10
  scan_range_m: 0.30
  line_max_tilt_deg: 35.0
  spot_offset_m: 0.03
  plane_tolerance_m: 0.015
  min_points_per_line: 100
  time_offset_plates: 2              # the first plates also swept there and back (the job's 0.1 m/s, 0.12 m,
                                     # crossing the plate at 25 deg) for the profilometer's time offset, through
                                     # the driver as the job's lines come (0: none); docs/calibration.md
  tcp_approach_m: 0.05
  clearance_m: 0.02
  obstacle_spacing_m: 0.01
  max_tries_per_pose: 50
  settle_s: 0.3
  joint_average_s: 0.2               # each sample's reported joints averaged over this long at rest (the encoders'
                                     # noise: one reading of 2e-5 rad moved the profilometer mount 0.06-0.2 mm)
  seed: 3
