# Profilometer to flange (planar constraints); written by calibrate_profilometer.
profilometer:
  parent: flange
  child: profilometer_optical_frame
  xyz_m: [0.07857040297, -0.002285558991, 0.09118738562]
  quaternion_xyzw: [0.000246319494811, -0.00330700331065, -0.709553555981, 0.704643707309]
  rms_mm: 0.01883
  iterations: 4
  planes: 9
  lines: 54
  points: 43200
  method: "planar constraints (Carlson et al. 2015): PCA planes + least squares, SO(3) projection"
  source: "simulated calibration routine, session results/calibration/sessions/profilometer"
