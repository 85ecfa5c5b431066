# The box of upright_box.yaml, which shares its name with the boxes of clutter.yaml and
# single_box.yaml but not their size: the library its GMM was trained from
# (upright_objects_suite.yaml -> models/perception/upright_objects_gmm.json).
name: upright_objects
description: the fixed-pose box of upright_box.yaml, for training its own model
seed: 4
placement: {mode: drop, drop_height: 0.02, settle_time: 4.0}
light_variation: {intensity: 0.2, position: 0.2, ambient: 0.25}
objects:
  - {name: red_box, shape: box, size: [0.09, 0.06, 0.13], mass: 0.3, color: [0.80, 0.15, 0.12],
     texture: {type: stripes, color2: [0.95, 0.85, 0.20], scale: 1}}
target: random
