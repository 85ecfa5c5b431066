# One ball dropped into the bin at a random position.
name: single_sphere
description: a single ball, dropped and settled
seed: 1
placement: {mode: drop}
light_variation: {intensity: 0.15, position: 0.15}
objects:
  - name: orange_ball
    shape: sphere
    radius: 0.035                 # m
    mass: 0.12
    color: [0.95, 0.50, 0.05]
target: orange_ball
