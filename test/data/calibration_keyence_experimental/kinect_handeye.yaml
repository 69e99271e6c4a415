# Shipped: the output of 'scripts/calibrate --sim --out DIR' (calibrate_sim, in process, the default world of
# config/sim.yaml, shipped seeds; session 5, after the joint averaging at rest and the spread line tilts), copied
# unchanged below. The pipeline believes this file; the world truth is only used to score it.
# Kinect hand-eye (Park-Martin); written by calibrate_handeye.
kinect_handeye:
  parent: flange
  child: kinect2_ir_optical_frame
  xyz_m: [-0.08682475753, 0.002628947511, 0.07307713334]
  quaternion_xyzw: [0.00389062647975, -0.00299059456601, 0.00530920125381, 0.999973865534]
  residual_mm: 0.1095
  residual_deg: 0.0206
  samples: 15
  method: "cv::calibrateHandEye PARK"
  source: "simulated calibration routine, session DIR/sessions/handeye"
