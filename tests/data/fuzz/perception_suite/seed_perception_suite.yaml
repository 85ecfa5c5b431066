# Perception evaluation and GMM training on the household items (pickbench eval-perception,
# pickbench train-gmm): each of the nine objects alone in six poses (upright and lying,
# alternately), and cluttered bins of five of them dropped at random.
name: household_perception
description: nine household items alone in six poses each, and cluttered bins of five
library: household.yaml
seed: 2021
noise: kinect_v1
single_poses: 6
clutter_frames: 16
clutter_objects: 5
min_visible_pixels: 300
gmm_model: ../models/perception/household_gmm.json
train_frames: 150
