# ur_driver (docs/driver.md). Units in key names. ~robot_ip and the other ~params of the node override these.
ur_driver:
  robot_ip: 127.0.0.1          # the fake controller; the lab's launch file sets the robot's address
  urscript_port: 30002
  realtime_port: 30003
  rtde_port: 30004
  dashboard_port: 29999
  state_interface: realtime    # realtime (30003) | rtde (30004, protocol v2, software >= 3.5)
  connect_timeout_s: 1.0
  receive_timeout_s: 0.5       # no state for this long: reconnect
  reconnect_min_s: 0.05
  reconnect_max_s: 2.0
  dashboard_timeout_s: 2.0
  rtde_frequency_hz: 125.0     # CB3; 500 on e-Series
  # Motion (movej v/a are scaled by the goal's speed_scale).
  joint_speed_rad_s: 1.0
  joint_acceleration_rad_s2: 1.4
  blend_radius_m: 0.0          # > 0 rounds the corners the planner validated: keep 0 near plants
  blend_reach_m_per_rad: 0.1
  servo_speed_rad_s: 0.5
  servo_min_step_s: 0.008
  servo_lookahead_s: 0.1
  servo_gain: 300.0
  tool_speed_m_s: 0.1             # movel (MODE_MOVEL)
  tool_acceleration_m_s2: 1.2
  stop_acceleration_rad_s2: 20.0   # stopj on cancel / stop: 1 rad/s halts in 50 ms
  # Path checks (config/robot.yaml operating limits).
  joint_lower_rad: [-6.283185, -6.283185, -6.283185, -6.283185, -6.283185, -6.283185]
  joint_upper_rad: [6.283185, 6.283185, 6.283185, 6.283185, 6.283185, 6.283185]
  max_waypoint_jump_rad: 3.141593
  start_tolerance_rad: 0.02
  # Goal judgement.
  stale_after_s: 0.25            # no state for this long blocks and aborts motion (125 Hz: 31 packets)
  goal_tolerance_rad: 0.001
  still_speed_rad_s: 0.005
  settle_samples: 3
  dense_step_rad: 0.02
  dense_min_waypoints: 10
  timeout_factor: 2.0
  timeout_margin_s: 5.0
  program_start_timeout_s: 1.0
  status_rate_hz: 10.0
