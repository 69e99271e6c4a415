# Shipped: the output of 'scripts/calibrate --sim --out DIR' (calibrate_sim, in process, the default world of
# config/sim.yaml, shipped seeds; session 5, after the joint averaging at rest and the spread line tilts), copied
# unchanged below. The pipeline believes this file; the world truth is only used to score it.
# Profilometer to flange (planar constraints); written by calibrate_profilometer.
profilometer:
  parent: flange
  child: profilometer_optical_frame
  xyz_m: [0.07859715553, -0.002309431103, 0.0912264315]
  quaternion_xyzw: [0.000294662658626, -0.00343137434757, -0.709544647009, 0.704652065026]
  rms_mm: 0.01297
  iterations: 3
  planes: 9
  lines: 90
  points: 72000
  time_offset_s: 0.00397794
  time_offset_se_s: 9.78194e-07
  sweeps: 8
  method: "planar constraints (Carlson et al. 2015): PCA planes + least squares, SO(3) projection; time offset: moving sweeps on one plane per plate"
  source: "simulated calibration routine, session DIR/sessions/profilometer"
