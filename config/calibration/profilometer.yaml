# Profilometer to flange (planar constraints); written by calibrate_profilometer.
profilometer:
  parent: flange
  child: profilometer_optical_frame
  xyz_m: [0.07867679121, -0.002296700765, 0.09123734263]
  quaternion_xyzw: [0.000377326878112, -0.0034732177471, -0.709544656623, 0.704651810925]
  rms_mm: 0.01943
  iterations: 3
  planes: 9
  lines: 90
  points: 72000
  time_offset_s: 0.00397926
  time_offset_se_s: 1.0141e-06
  sweeps: 8
  method: "planar constraints (Carlson et al. 2015): PCA planes + least squares, SO(3) projection; time offset: moving sweeps on one plane per plate"
  source: "simulated calibration routine, session results/calibration/sessions/profilometer (scripts/calibrate --sim)"
