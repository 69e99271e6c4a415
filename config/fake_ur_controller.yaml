# Fake UR controller (fake_ur area): ports of the real controller on 127.0.0.1, UR10 limits. Units in key names.
fake_ur_controller:
  bind_address: 127.0.0.1
  urscript_port: 30002
  realtime_port: 30003
  rtde_port: 30004
  dashboard_port: 29999
  control_rate_hz: 125.0
  movel_reach_m: 1.0
  max_joint_speed_rad_s: [2.094, 2.094, 3.142, 3.142, 3.142, 3.142]
  max_joint_acceleration_rad_s2: 15.0
  protective_stop_deceleration_rad_s2: 30.0
  # config/robot.yaml home_rad
  initial_q_rad: [3.141593, -2.0, 1.9, -1.470796, -1.570796, 0.0]
