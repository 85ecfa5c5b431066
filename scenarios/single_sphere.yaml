# One ball in the bin, placed explicitly.
name: single_sphere
description: a single ball resting on the bin floor
seed: 1
objects:
  - name: orange_ball
    shape: sphere
    radius: 0.035                 # m
    mass: 0.12
    color: [0.95, 0.50, 0.05]
    pose: {xyz: [-0.02, -0.03, 0.035], rpy: [0, 0, 0]}
target: orange_ball
