# Eight mixed household-like objects dropped into the bin from the seed and settled.
name: clutter
description: cluttered bin of 8 boxes, cylinders and spheres, dropped at random and settled
seed: 7
placement:
  mode: drop
  drop_height: 0.02
  settle_time: 4.0
light_variation: {intensity: 0.2, position: 0.2, ambient: 0.25}
objects:
  - {name: red_box, shape: box, size: [0.05, 0.09, 0.13], mass: 0.30, color: [0.80, 0.15, 0.12],
     texture: {type: stripes, color2: [0.95, 0.85, 0.20], scale: 1}}
  - {name: blue_box, shape: box, size: [0.07, 0.07, 0.05], mass: 0.15, color: [0.15, 0.30, 0.80]}
  - {name: yellow_box, shape: box, size: [0.04, 0.12, 0.06], mass: 0.20, color: [0.90, 0.80, 0.10]}
  - {name: green_can, shape: cylinder, radius: 0.033, height: 0.11, mass: 0.35, color: [0.10, 0.60, 0.25]}
  - {name: white_bottle, shape: cylinder, radius: 0.028, height: 0.14, mass: 0.25, color: [0.92, 0.92, 0.90],
     texture: {type: checker, color2: [0.20, 0.40, 0.90], scale: 2}}
  - {name: purple_cup, shape: cylinder, radius: 0.04, height: 0.08, mass: 0.10, color: [0.55, 0.20, 0.65]}
  - {name: orange_ball, shape: sphere, radius: 0.035, mass: 0.12, color: [0.95, 0.50, 0.05]}
  - {name: pink_ball, shape: sphere, radius: 0.028, mass: 0.06, color: [0.95, 0.45, 0.65]}
target: random
