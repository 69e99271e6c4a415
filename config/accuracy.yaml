# The paper's probing-accuracy test (loader: include/leaf_probe/probing/accuracy_test.h; scripts/accuracy).
# Units in the key names; base_link frame.
accuracy:
  face_size_m: 0.09                # paper: 90 mm x 90 mm square face of a calibration block
  block_thickness_m: 0.03
  face_centre_m: [0.80, 0.0, 0.0]  # where the operator puts the face centroid (nominal)
  orientations: [x0, x+30, x-30, x+60, x-60, y0, y+30, y-30, y+60, y-60]  # paper Fig. 13: about base X and Y
  repeats: 3                       # paper: three
  probe: raman_6mm                 # probed perpendicularly (approach 90 deg), a name from config/probes.yaml
  scan_range_m: 0.30               # profilometer range to the face centroid (valid 0.155..0.445 m)
  scan_margin_m: 0.03              # sweeps start and end this far beyond the face
  crop_margin_m: 0.02              # scan points kept this far around the nominal face
  plane_inlier_m: 0.0005           # face extraction: points within this of the plane
  ransac_iterations: 400
  max_normal_deviation_deg: 20.0   # the face is sought within this of its nominal orientation
  edge_quantile: 0.005             # the face's edges: these quantiles of its points along each edge
  min_face_fraction: 0.5           # a face needs this fraction of its area in points (1 mm grid)
  seed: 1
# The simulated operator (world side, never read by the routine): how far from nominal the block ends up.
placement:
  position_sigma_m: 0.002          # per axis
  angle_sigma_deg: 0.5
  seed: 3
