# Two objects, two poses each, two cluttered frames: for tests.
name: tiny
library: two_objects.yaml
seed: 5
single_poses: 2
clutter_frames: 2
clutter_objects: 0
gmm_model: tiny_gmm.json
train_frames: 4
