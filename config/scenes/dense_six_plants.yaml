# A full chamber (issue 24): six plants in two rows of three, pots 0.30 m apart, canopies touching and leaves at three
# heights: pots of 0.14, 0.20 and 0.26 m and plants of three heights, artificial and maize, leaves drawn longer than the
# species' own so that neighbours' leaves reach into each other and the taller plants' leaves overhang the shorter
# ones'. Unlike the shipped scenes it is not the paper's set-up; it tests the extra views and plant separation.
scene:
  name: dense_six_plants
  chamber:
    interior_min_m: [0.35, -0.90, -0.55]
    interior_max_m: [1.35, 0.90, 1.00]
  pots:
    - {position_m: [0.70, -0.30], diameter_m: 0.28, height_m: 0.14, plant: {species: artificial, seed: 61, height_m: 0.30, leaf_length_scale: 1.4}}
    - {position_m: [0.70, 0.00], diameter_m: 0.28, height_m: 0.20, plant: {species: maize, seed: 62, height_m: 0.24, leaf_length_scale: 1.2}}
    - {position_m: [0.70, 0.30], diameter_m: 0.28, height_m: 0.26, plant: {species: artificial, seed: 63, height_m: 0.20, leaf_length_scale: 1.3}}
    - {position_m: [1.00, -0.30], diameter_m: 0.28, height_m: 0.20, plant: {species: maize, seed: 64, height_m: 0.34, leaf_length_scale: 1.2}}
    - {position_m: [1.00, 0.00], diameter_m: 0.28, height_m: 0.26, plant: {species: artificial, seed: 65, height_m: 0.38, leaf_length_scale: 1.4, leaf_count: 10}}
    - {position_m: [1.00, 0.30], diameter_m: 0.28, height_m: 0.14, plant: {species: artificial, seed: 66, height_m: 0.26, leaf_length_scale: 1.5}}
