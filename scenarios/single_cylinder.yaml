# One cylinder (a can) dropped into the bin at a random position and orientation.
name: single_cylinder
description: a single can, dropped and settled
seed: 1
placement: {mode: drop}
light_variation: {intensity: 0.15, position: 0.15}
objects:
  - name: green_can
    shape: cylinder
    radius: 0.033                 # m
    height: 0.12                  # m
    mass: 0.35
    color: [0.10, 0.60, 0.25]
target: green_can
