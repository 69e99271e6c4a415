# The growth chamber without pots, for calibration (launch/sim_calibrate.launch puts the calibration fixture of
# config/calibration_routine.yaml into it). base_link coordinates, metres.
scene:
  name: empty_chamber
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
    wall_thickness_m: 0.05
    open_front: true
    mobile_base: true
    mobile_base_min_m: [-0.40, -0.35, -0.60]
    mobile_base_max_m: [0.40, 0.35, -0.01]
  pots: []
