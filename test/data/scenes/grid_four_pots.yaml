# Test scene unlike the shipped ones (visit-order figures, scripts/compare_orders): four pots in a 2 x 2 block
# instead of a row (x = 0.72 / 0.98 m, y = -0.17 / 0.17 m), two of them taller, other diameters and plant seeds.
# base_link coordinates, metres. Run with the default four plants.
scene:
  name: grid_four_pots
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
    wall_thickness_m: 0.05
    open_front: true
    mobile_base: true
    mobile_base_min_m: [-0.40, -0.35, -0.60]
    mobile_base_max_m: [0.40, 0.35, -0.01]
  pots:
    - {position_m: [0.72, -0.17], diameter_m: 0.24, height_m: 0.20, plant: {species: artificial, seed: 61}}
    - {position_m: [0.72, 0.17], diameter_m: 0.24, height_m: 0.26, plant: {species: artificial, seed: 62}}
    - {position_m: [0.98, -0.17], diameter_m: 0.26, height_m: 0.24, plant: {species: artificial, seed: 63}}
    - {position_m: [0.98, 0.17], diameter_m: 0.26, height_m: 0.20, plant: {species: artificial, seed: 64}}
