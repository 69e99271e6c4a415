# Two neighbouring pots of the mock-up (config/scenes/mockup_four_plants.yaml, its second and third plants, 0.30 m
# apart, leaves reaching towards each other): the node-suite job test (sim_job.test) with k-means on two plants.
scene:
  name: two_plants
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
    wall_thickness_m: 0.05
    open_front: true
    mobile_base: true
    mobile_base_min_m: [-0.40, -0.35, -0.60]
    mobile_base_max_m: [0.40, 0.35, -0.01]
  pots:
    - {position_m: [0.85, -0.15], diameter_m: 0.28, height_m: 0.20, plant: {species: artificial, seed: 12}}
    - {position_m: [0.85, 0.15], diameter_m: 0.28, height_m: 0.20, plant: {species: artificial, seed: 13}}
