# Test scene unlike the shipped ones (scanning, simulated_job_scenes_test): a tall plant (0.45 m above the soil) in
# a short, narrow pot (0.10 m, rim at z = -0.45 m) 0.10 m from the chamber's right side wall, and a short soybean
# in a wide pot (rim at z = -0.29 m) pushed towards the chamber's far left corner (0.10 m from the back wall, 0.09 m
# from the left wall; near the arm's reach). The chamber is the configured one (the URDF's walls, job.yaml's crop
# box): a user describes their chamber in the config, the plants are what the job must cope with.
scene:
  name: tall_plant_by_the_wall
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
  pots:
    - {position_m: [0.80, -0.72], diameter_m: 0.16, height_m: 0.10, soil_depth_m: 0.02, plant: {species: artificial, seed: 71, height_m: 0.45}}
    - {position_m: [1.10, 0.66], diameter_m: 0.30, height_m: 0.26, soil_depth_m: 0.02, plant: {species: soybean, seed: 72}}
