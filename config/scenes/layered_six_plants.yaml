# Leaves under leaves (issue 24, extra views): six plants in two rows of three, pots 0.30 m apart of 0.16 and 0.22 m,
# tall plants (0.38-0.45 m) with many broad leaves (artificial: 12-14 leaves 1.3-1.5x as wide as drawn; soybean:
# 7-8 trifoliate nodes), so that the upper leaves of each plant hide its lower ones from above. Unlike the shipped
# scenes, a quarter of its leaves over 10 cm^2 get no probing candidate from the top passes alone (docs/perception.md
# "Extra views": 73 of 96 with the top passes, 90 of 96 with 20 s of extra views per plant).
scene:
  name: layered_six_plants
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
  pots:
    - {position_m: [0.70, -0.30], diameter_m: 0.24, height_m: 0.16, plant: {species: artificial, seed: 71, height_m: 0.42, leaf_length_scale: 1.2, leaf_width_scale: 1.4, leaf_count: 12}}
    - {position_m: [0.70, 0.00], diameter_m: 0.24, height_m: 0.22, plant: {species: soybean, seed: 72, height_m: 0.40, leaf_count: 7}}
    - {position_m: [0.70, 0.30], diameter_m: 0.24, height_m: 0.16, plant: {species: artificial, seed: 73, height_m: 0.45, leaf_length_scale: 1.1, leaf_width_scale: 1.5, leaf_count: 14}}
    - {position_m: [1.00, -0.30], diameter_m: 0.24, height_m: 0.22, plant: {species: artificial, seed: 74, height_m: 0.40, leaf_length_scale: 1.3, leaf_width_scale: 1.3, leaf_count: 12}}
    - {position_m: [1.00, 0.00], diameter_m: 0.24, height_m: 0.16, plant: {species: soybean, seed: 75, height_m: 0.45, leaf_count: 8}}
    - {position_m: [1.00, 0.30], diameter_m: 0.24, height_m: 0.22, plant: {species: artificial, seed: 76, height_m: 0.38, leaf_length_scale: 1.2, leaf_width_scale: 1.4, leaf_count: 13}}
