# One upright cylinder (a can) in the bin, placed explicitly.
name: single_cylinder
description: a single can standing upright near the centre of the bin
seed: 1
objects:
  - name: green_can
    shape: cylinder
    radius: 0.033                 # m
    height: 0.12                  # m
    mass: 0.35
    color: [0.10, 0.60, 0.25]
    pose: {xyz: [0.02, 0.03, 0.06], rpy: [0, 0, 0]}
target: green_can
