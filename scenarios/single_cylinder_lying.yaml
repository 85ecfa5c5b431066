# One can dropped into the bin at a random place and orientation from the seed: it lies on its
# side (or stands, as it falls), against a wall or in a corner as often as in the middle.
name: single_cylinder_lying
description: a single can dropped anywhere in the bin, lying as it fell
seed: 2
placement: {mode: drop, drop_height: 0.02, margin: 0.01}
light_variation: {intensity: 0.15, position: 0.15}
objects:
  - name: green_can
    shape: cylinder
    radius: 0.033                 # m
    height: 0.12                  # m
    mass: 0.35
    color: [0.10, 0.60, 0.25]
target: green_can
