# One ball dropped into the bin at a random place from the seed: it rolls to rest wherever it
# stops, often against a wall or in a corner.
name: single_sphere_dropped
description: a single ball dropped anywhere in the bin
seed: 2
placement: {mode: drop, drop_height: 0.02, margin: 0.01}
light_variation: {intensity: 0.15, position: 0.15}
objects:
  - name: orange_ball
    shape: sphere
    radius: 0.035                 # m
    mass: 0.12
    color: [0.95, 0.50, 0.05]
target: orange_ball
