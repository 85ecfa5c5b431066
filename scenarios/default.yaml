# The default scenario: five objects dropped into the middle bin of the rack, a random
# target, a Kinect v1 class wrist camera. Every key not given here takes its default
# (see scenarios/README.md).
name: default
description: five mixed objects dropped into the bin, random target
seed: 42
camera:
  noise: kinect_v1
  fixed: {xyz: [-0.50, -1.60, 1.80], rpy: [-2.010, 0.0, -0.581]}   # overview from the side
placement:
  mode: drop
light_variation: {intensity: 0.15, position: 0.15}
objects:
  - {name: red_box, shape: box, size: [0.05, 0.09, 0.13], mass: 0.30, color: [0.80, 0.15, 0.12]}
  - {name: blue_box, shape: box, size: [0.07, 0.07, 0.05], mass: 0.15, color: [0.15, 0.30, 0.80]}
  - {name: green_can, shape: cylinder, radius: 0.033, height: 0.11, mass: 0.35, color: [0.10, 0.60, 0.25]}
  - {name: white_bottle, shape: cylinder, radius: 0.028, height: 0.14, mass: 0.25, color: [0.92, 0.92, 0.90]}
  - {name: orange_ball, shape: sphere, radius: 0.035, mass: 0.12, color: [0.95, 0.50, 0.05]}
target: random
