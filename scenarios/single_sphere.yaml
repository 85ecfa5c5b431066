# One ball in the bin at a random position from the seed.
name: single_sphere
description: a single ball at a random place
seed: 1
placement: {mode: packed, margin: 0.06}   # clear of the walls, so that both fingers fit beside it
light_variation: {intensity: 0.15, position: 0.15}
objects:
  - name: orange_ball
    shape: sphere
    radius: 0.035                 # m
    mass: 0.12
    color: [0.95, 0.50, 0.05]
target: orange_ball
