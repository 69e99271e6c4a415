# Profilometer to flange (planar constraints); written by calibrate_profilometer.
profilometer:
  parent: flange
  child: profilometer_optical_frame
  xyz_m: [0.07854198627, -0.002287842562, 0.09126088136]
  quaternion_xyzw: [0.000238658621743, -0.00333719144361, -0.709549475985, 0.704647676023]
  rms_mm: 0.02112
  iterations: 3
  planes: 9
  lines: 90
  points: 72000
  method: "planar constraints (Carlson et al. 2015): PCA planes + least squares, SO(3) projection"
  source: "simulated calibration routine, session results/calibration/sessions/profilometer"
