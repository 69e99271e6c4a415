# UR10 operating parameters (loader: include/leaf_probe/robot/robot_config.h, docs/robot.md).
# Geometry (link boxes, sensing unit, mobile base, chamber walls) lives in the URDF.
robot:
  # Relative to this file's directory.
  urdf: urdf/ur10_leaf_probe.urdf
  # Operating joint limits, rad (the UR10's +-2 pi; may be set tighter than the URDF).
  joint_lower_rad: [-6.283185, -6.283185, -6.283185, -6.283185, -6.283185, -6.283185]
  joint_upper_rad: [6.283185, 6.283185, 6.283185, 6.283185, 6.283185, 6.283185]
  # Roadmap sampling ranges, rad: elbow-up arm reaching into the chamber in front (+x), tool roughly downwards.
  # Each range < 180 deg; the last joint 45 deg so the sensor cables never twist (paper). Joints 1..5 cover the
  # 1st..99th percentile of collision-free elbow-up IK solutions for probe poses over the pots (tilt <= 60 deg),
  # see docs/robot.md; wrist 3 is centred on 0 (the probing-pose search chooses the spin about the probe axis).
  sampling_lower_rad: [1.9, -2.3, 0.2, -3.9, -2.6, -0.392699]
  sampling_upper_rad: [4.0, 0.0, 2.7, -0.9, -0.4, 0.392699]
  # Start and parking configuration: elbow up, tool pointing down above the open chamber front; collision-free.
  home_rad: [3.141593, -2.0, 1.9, -1.470796, -1.570796, 0.0]
  # The job's arm keeps its links this far apart and from the base, walls and mobile base (self-collision tests of
  # the pose search, the planner and the validator; the sim's auditor tests the true arm without it). Off: the
  # sweeps fold the forearm to the sensing unit's boxes, and 1 mm already leaves a plant by the chamber wall (scene
  # tall_plant_by_the_wall) without a collision-free sweep, 3 mm the mock-up's first plant (docs/robot.md).
  self_collision_clearance_m: 0.0
  # ... and from the fixed parts (mobile base, chamber walls), which do not move out of the way: the real arm stands
  # within its encoder offsets and the calibration's residual of the model (maize_twisted: the true elbow grazed the
  # mobile base's edge on a final approach planned with 0). 2 mm keeps 57,708 of the 57,748 roadmap edges; 3 mm
  # already drops a fifth of them (45,103) and leaves the first imaging view unconnected (docs/robot.md).
  fixed_parts_clearance_m: 0.002
