# The profilometer calibrated through a keyence_experimental-style driver (lines stamped on arrival 8 +- 3 ms late,
# every other line): sim_calibrate.launch driver_style:=keyence_experimental time_scale:=6 lines_per_plate:=10
# time_offset_plates:=2, then run_profilometer (session 13, 2026-12-24), copied unchanged below; the source path
# was a temporary folder. tcp.yaml and kinect_handeye.yaml are config/calibration's.
# Profilometer to flange (planar constraints); written by calibrate_profilometer.
profilometer:
  parent: flange
  child: profilometer_optical_frame
  xyz_m: [0.07861013617, -0.002305420807, 0.09118568674]
  quaternion_xyzw: [0.000304941147164, -0.00341130335073, -0.709529076824, 0.704667836048]
  rms_mm: 0.01294
  iterations: 3
  planes: 5
  lines: 50
  points: 39215
  time_offset_s: -0.00994957
  time_offset_se_s: 2.37045e-06
  sweeps: 4
  method: "planar constraints (Carlson et al. 2015): PCA planes + least squares, SO(3) projection; time offset: moving sweeps on one plane per plate"
  source: "guided routine through ur_driver, session /tmp/kc/keyence/out/sessions/profilometer"
