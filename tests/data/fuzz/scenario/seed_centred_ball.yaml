# A ball in the middle of the bin, placed explicitly (the same scene for every seed).
name: centred_ball
description: one ball at a known position
seed: 1
objects:
  - name: orange_ball
    shape: sphere
    radius: 0.035
    mass: 0.12
    color: [0.95, 0.50, 0.05]
    pose: {xyz: [0.0, 0.0, 0.035]}
target: orange_ball
