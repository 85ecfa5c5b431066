# Nine household-like items like those of the GMM grasp-handle paper's own dataset (four
# boxes, three cylinders, two balls), dropped into the bin and settled. Used by the
# perception suite (scenarios/perception_suite.yaml) for single-object poses and clutter,
# and as a cluttered pick scenario.
name: household
description: four boxes, three cylinders and two balls of household sizes and colours, dropped
seed: 21
placement:
  mode: drop
  drop_height: 0.02
  settle_time: 4.0
light_variation: {intensity: 0.2, position: 0.2, ambient: 0.25}
objects:
  - {name: toothpaste, shape: box, size: [0.16, 0.045, 0.040], mass: 0.12, color: [0.92, 0.92, 0.95],
     texture: {type: stripes, color2: [0.85, 0.10, 0.10], scale: 2}}
  - {name: soap, shape: box, size: [0.095, 0.065, 0.035], mass: 0.12, color: [0.30, 0.55, 0.90]}
  - {name: tissues, shape: box, size: [0.12, 0.085, 0.085], mass: 0.10, color: [0.95, 0.75, 0.30],
     texture: {type: checker, color2: [0.95, 0.95, 0.85], scale: 2}}
  - {name: bulb, shape: box, size: [0.065, 0.065, 0.11], mass: 0.08, color: [0.20, 0.65, 0.30]}
  - {name: creamer, shape: cylinder, radius: 0.040, height: 0.14, mass: 0.35, color: [0.55, 0.30, 0.15]}
  - {name: coffee, shape: cylinder, radius: 0.045, height: 0.10, mass: 0.30, color: [0.85, 0.20, 0.20],
     texture: {type: stripes, color2: [0.15, 0.15, 0.15], scale: 1}}
  - {name: glue, shape: cylinder, radius: 0.025, height: 0.12, mass: 0.15, color: [0.95, 0.95, 0.40]}
  - {name: black_ball, shape: sphere, radius: 0.035, mass: 0.10, color: [0.12, 0.12, 0.14]}
  - {name: red_green_ball, shape: sphere, radius: 0.040, mass: 0.12, color: [0.85, 0.15, 0.15],
     texture: {type: checker, color2: [0.15, 0.70, 0.20], scale: 2}}
target: random
