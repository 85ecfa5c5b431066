# A box standing upright in the middle of the bin, its narrow side towards the robot,
# placed explicitly (the same scene for every seed).
name: upright_box
description: one upright box at a known pose
seed: 1
objects:
  - name: red_box
    shape: box
    size: [0.09, 0.06, 0.13]
    mass: 0.3
    color: [0.80, 0.15, 0.12]
    texture: {type: stripes, color2: [0.95, 0.85, 0.20], scale: 1}
    pose: {xyz: [0.0, 0.0, 0.065], rpy: [0, 0, 0.15]}
target: red_box
