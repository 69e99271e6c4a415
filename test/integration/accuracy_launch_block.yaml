# accuracy_launch.test: the world at start-up, the block at x0 placed off nominal (about 2.4 mm, 0.5 deg of tilt,
# 1.5 deg about z). sim_world/place_block moves it to each orientation the runner asks for.
scene:
  name: accuracy_launch_block
  blocks:
    - name: calibration_block
      size_m: [0.09, 0.09, 0.03]
      centre_m: [0.7987, 0.0016, -0.0162]
      rpy_deg: [-0.3, 0.45, -1.5]
