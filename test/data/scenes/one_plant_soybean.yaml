# Test scene unlike the shipped ones (sim_faults rostests): one soybean plant in a taller, narrower pot off the
# chamber's centre line, other seed.
scene:
  name: one_plant_soybean
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
  pots:
    - {position_m: [0.82, 0.12], diameter_m: 0.24, height_m: 0.26, soil_depth_m: 0.02, plant: {species: soybean, seed: 61}}
