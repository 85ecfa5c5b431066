# One box dropped into the bin at a random position and orientation from the seed.
name: single_box
description: a single cereal-box-like box, dropped and settled
seed: 1
placement: {mode: drop}
light_variation: {intensity: 0.15, position: 0.15}
objects:
  - name: red_box
    shape: box
    size: [0.09, 0.06, 0.13]      # m, full extents
    mass: 0.3                     # kg
    color: [0.80, 0.15, 0.12]
    texture: {type: stripes, color2: [0.95, 0.85, 0.20], scale: 1}
target: red_box
