# Kinect hand-eye (Park-Martin); written by calibrate_handeye.
kinect_handeye:
  parent: flange
  child: kinect2_ir_optical_frame
  xyz_m: [-0.08732101977, 0.003447702202, 0.07308584305]
  quaternion_xyzw: [0.00438396658603, -0.00276387213961, 0.0060077099073, 0.999968524139]
  residual_mm: 0.3577
  residual_deg: 0.08077
  samples: 12
  method: "cv::calibrateHandEye PARK"
  source: "simulated calibration routine, session results/calibration/sessions/handeye"
