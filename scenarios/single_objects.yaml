# The objects of single_box.yaml and single_cylinder.yaml, which share their names with objects
# of clutter.yaml but not their sizes: the library their GMMs were trained from
# (single_objects_suite.yaml -> models/perception/single_objects_gmm.json), so that each is
# picked with a model of its own (scenarios/README.md, "Trained models of the objects").
name: single_objects
description: the single-object scenarios' box and can, for training their own models
seed: 3
placement: {mode: drop, drop_height: 0.02, settle_time: 4.0}
light_variation: {intensity: 0.2, position: 0.2, ambient: 0.25}
objects:
  - {name: red_box, shape: box, size: [0.07, 0.055, 0.13], mass: 0.3, color: [0.80, 0.15, 0.12],
     texture: {type: stripes, color2: [0.95, 0.85, 0.20], scale: 1}}
  - {name: green_can, shape: cylinder, radius: 0.033, height: 0.12, mass: 0.35, color: [0.10, 0.60, 0.25]}
target: random
