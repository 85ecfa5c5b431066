# One box standing upright in the bin at a random position and heading from the seed.
name: single_box
description: a single cereal-box-like box standing at a random place and heading
seed: 1
placement: {mode: packed, margin: 0.06}   # clear of the walls, so that both fingers fit beside it
light_variation: {intensity: 0.15, position: 0.15}
objects:
  - name: red_box
    shape: box
    size: [0.07, 0.055, 0.13]     # m, full extents
    mass: 0.3                     # kg
    color: [0.80, 0.15, 0.12]
    texture: {type: stripes, color2: [0.95, 0.85, 0.20], scale: 1}
target: red_box
