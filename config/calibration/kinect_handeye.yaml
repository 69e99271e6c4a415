# Kinect hand-eye (Park-Martin); written by calibrate_handeye.
kinect_handeye:
  parent: flange
  child: kinect2_ir_optical_frame
  xyz_m: [-0.08642684421, 0.002702627854, 0.07329987713]
  quaternion_xyzw: [0.00392678192492, -0.00321946112342, 0.00555070752866, 0.999971702149]
  residual_mm: 0.1876
  residual_deg: 0.05135
  samples: 16
  method: "cv::calibrateHandEye PARK"
  source: "simulated calibration routine, session results/calibration/sessions/handeye"
