# One can standing upright in the bin at a random position from the seed.
name: single_cylinder
description: a single can standing at a random place
seed: 1
placement: {mode: packed, margin: 0.06}   # clear of the walls, so that both fingers fit beside it
light_variation: {intensity: 0.15, position: 0.15}
objects:
  - name: green_can
    shape: cylinder
    radius: 0.033                 # m
    height: 0.12                  # m
    mass: 0.35
    color: [0.10, 0.60, 0.25]
target: green_can
