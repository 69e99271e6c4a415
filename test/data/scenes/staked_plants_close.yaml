# Test scene unlike the shipped ones (scanning, simulated_job_scenes_test): three plants close together (pots 2 cm
# apart, leaves interleaving from above), the middle one tied to a bamboo-like stake (1.2 cm square, 0.50 m tall,
# standing on the pot floor and rising ~0.1 m above the leaves), pots of three heights (rims at z = -0.27, -0.40,
# -0.33 m), other seeds.
scene:
  name: staked_plants_close
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
  pots:
    - {position_m: [0.88, -0.22], diameter_m: 0.20, height_m: 0.28, soil_depth_m: 0.02, plant: {species: soybean, seed: 81}}
    - {position_m: [0.86, 0.00], diameter_m: 0.20, height_m: 0.15, soil_depth_m: 0.02, plant: {species: artificial, seed: 82}}
    - {position_m: [0.90, 0.22], diameter_m: 0.20, height_m: 0.22, soil_depth_m: 0.02, plant: {species: maize, seed: 83}}
  blocks:
    - {name: stake, size_m: [0.012, 0.012, 0.50], centre_m: [0.90, 0.025, -0.27], rpy_deg: [0, 0, 0]}
