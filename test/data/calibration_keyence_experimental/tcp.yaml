# Shipped: the output of 'scripts/calibrate --sim --out DIR' (calibrate_sim, in process, the default world of
# config/sim.yaml, shipped seeds; session 5, after the joint averaging at rest and the spread line tilts), copied
# unchanged below. The pipeline believes this file; the world truth is only used to score it.
# TCP (probe tip) calibration, paper Eq. 3; written by calibrate_tcp.
tcp:
  tip_in_flange_m: [0.08841470897, 0.02498883609, 0.2513342791]
  standard_error_mm: [0.03385, 0.03182, 0.02282]
  residual_rms_mm: 0.1195
  poses: 8
  source: "simulated calibration routine, session DIR/sessions/tcp"
