# The accuracy test's block (launch/accuracy.launch sim:=true) at orientation x0 (face levelled), as a simulated
# operator placed it: about 1.7 mm and 0.9 deg off the nominal face of config/accuracy.yaml (centroid 0.80, 0, 0).
# The simulated sensors render it; accuracy_runner scores against it (the world's truth), never against its scan.
scene:
  name: accuracy_block_x0
  blocks:
    - name: calibration_block
      size_m: [0.09, 0.09, 0.03]
      centre_m: [0.8014, -0.0009, -0.0144]
      rpy_deg: [0.35, -0.2, 0.8]
