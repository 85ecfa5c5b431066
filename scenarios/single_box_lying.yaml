# One box dropped into the bin at a random place and orientation from the seed: it lies where it
# falls, against a wall or in a corner as often as in the middle.
name: single_box_lying
description: a single cereal-box-like box dropped anywhere in the bin, lying as it fell
seed: 2
placement: {mode: drop, drop_height: 0.02, margin: 0.01}
light_variation: {intensity: 0.15, position: 0.15}
objects:
  - name: red_box
    shape: box
    size: [0.07, 0.055, 0.13]     # m, full extents
    mass: 0.3                     # kg
    color: [0.80, 0.15, 0.12]
    texture: {type: stripes, color2: [0.95, 0.85, 0.20], scale: 1}
target: red_box
