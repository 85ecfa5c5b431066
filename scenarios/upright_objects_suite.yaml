# Perception suite of upright_box.yaml's box (its own model; see upright_objects.yaml):
# pickbench train-gmm scenarios/upright_objects_suite.yaml --frames 40
name: upright_objects
description: the box of upright_box.yaml alone
library: upright_objects.yaml
seed: 2024
noise: kinect_v1
single_poses: 6
clutter_frames: 8
clutter_objects: 0
min_visible_pixels: 300
gmm_model: ../models/perception/upright_objects_gmm.json
train_frames: 40
