# Clear the bin (VGN protocol): five objects dropped and settled, then picked one after the
# other from the same scene until the bin is clear, no grasp is found or two picks in a row
# fail. Each trial is one round; each pick is one record.
name: clutter_declutter
description: a pile of five boxes, cylinders and spheres, cleared pick by pick
seed: 11
placement:
  mode: drop
  drop_height: 0.02
  settle_time: 4.0
light_variation: {intensity: 0.2, position: 0.2, ambient: 0.25}
objects:
  - {name: red_box, shape: box, size: [0.05, 0.09, 0.13], mass: 0.30, color: [0.80, 0.15, 0.12],
     texture: {type: stripes, color2: [0.95, 0.85, 0.20], scale: 1}}
  - {name: blue_box, shape: box, size: [0.07, 0.07, 0.05], mass: 0.15, color: [0.15, 0.30, 0.80]}
  - {name: green_can, shape: cylinder, radius: 0.033, height: 0.11, mass: 0.35, color: [0.10, 0.60, 0.25]}
  - {name: purple_cup, shape: cylinder, radius: 0.04, height: 0.08, mass: 0.10, color: [0.55, 0.20, 0.65]}
  - {name: orange_ball, shape: sphere, radius: 0.035, mass: 0.12, color: [0.95, 0.50, 0.05]}
target: random
campaign: {declutter: true}
