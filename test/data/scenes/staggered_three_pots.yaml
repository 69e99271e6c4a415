# Test scene unlike the shipped ones (visit-order figures, scripts/compare_orders): three pots staggered in depth
# instead of a row (x = 0.78 / 0.95 / 0.80 m), 0.40 m apart sideways, one of them taller, other plant seeds.
# base_link coordinates, metres. Run with PROBE_JOB_ARGS="--plants 3".
scene:
  name: staggered_three_pots
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
    wall_thickness_m: 0.05
    open_front: true
    mobile_base: true
    mobile_base_min_m: [-0.40, -0.35, -0.60]
    mobile_base_max_m: [0.40, 0.35, -0.01]
  pots:
    - {position_m: [0.78, -0.40], diameter_m: 0.28, height_m: 0.20, plant: {species: artificial, seed: 31}}
    - {position_m: [0.95, 0.00], diameter_m: 0.24, height_m: 0.26, plant: {species: artificial, seed: 32}}
    - {position_m: [0.80, 0.40], diameter_m: 0.28, height_m: 0.20, plant: {species: artificial, seed: 33}}
