# Test scene unlike the shipped ones (simulated_job_scenes_test, one plant so the job runs in seconds): a tall
# soybean (0.40 m above the soil) in a short, narrow pot (0.12 m, rim at z = -0.43 m) 0.09 m from the chamber's
# right side wall, tied to a stake (1.2 cm square) that rises ~8 cm above its leaves.
scene:
  name: staked_plant_by_the_wall
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
  pots:
    - {position_m: [0.86, -0.72], diameter_m: 0.18, height_m: 0.12, soil_depth_m: 0.02, plant: {species: soybean, seed: 91, height_m: 0.40}}
  blocks:
    - {name: stake, size_m: [0.012, 0.012, 0.55], centre_m: [0.88, -0.70, -0.27], rpy_deg: [0, 0, 0]}
