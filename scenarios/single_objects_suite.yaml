# Perception suite of the single-object scenarios' box and can (their own models; see
# single_objects.yaml): pickbench train-gmm scenarios/single_objects_suite.yaml --frames 60
name: single_objects
description: the box of single_box.yaml and the can of single_cylinder.yaml, alone and together
library: single_objects.yaml
seed: 2023
noise: kinect_v1
single_poses: 6
clutter_frames: 8
clutter_objects: 0
min_visible_pixels: 300
gmm_model: ../models/perception/single_objects_gmm.json
train_frames: 60
