# One box lying in the middle of the bin, placed explicitly.
name: single_box
description: a single cereal-box-like box, upright in the centre of the bin
seed: 1
objects:
  - name: red_box
    shape: box
    size: [0.06, 0.10, 0.14]      # m, full extents
    mass: 0.3                     # kg
    color: [0.80, 0.15, 0.12]
    texture: {type: stripes, color2: [0.95, 0.85, 0.20], scale: 1}
    pose: {xyz: [0.0, 0.0, 0.07], rpy: [0, 0, 0.3]}   # bin frame, resting on the floor
target: red_box
