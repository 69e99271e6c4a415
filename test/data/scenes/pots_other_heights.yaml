# Test scene unlike the shipped ones (leaf_segmenter_scene_test): pots of other heights (rims at z = -0.17, -0.45
# and -0.25 m against the shipped -0.35 m), diameters and soil depths, one plant of each species, other seeds.
scene:
  name: pots_other_heights
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
  pots:
    - {position_m: [0.85, -0.36], diameter_m: 0.22, height_m: 0.38, soil_depth_m: 0.04, plant: {species: artificial, seed: 51}}
    - {position_m: [0.80, 0.00], diameter_m: 0.18, height_m: 0.10, soil_depth_m: 0.03, plant: {species: soybean, seed: 52}}
    - {position_m: [0.90, 0.36], diameter_m: 0.32, height_m: 0.30, soil_depth_m: 0.01, plant: {species: maize, seed: 53}}
