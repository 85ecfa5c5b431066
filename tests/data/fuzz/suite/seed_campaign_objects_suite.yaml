# The objects of the pick scenarios (clutter.yaml is a superset of single_box, single_cylinder,
# single_sphere, default and clutter_declutter): pickbench train-gmm on this suite writes the
# GMM and histogram models that planner gmm_handles uses in pickbench run.
name: campaign_objects
description: the eight objects of the pick scenarios alone in six poses each, and piles of five
library: clutter.yaml
seed: 2022
noise: kinect_v1
single_poses: 6
clutter_frames: 16
clutter_objects: 5
min_visible_pixels: 300
gmm_model: ../models/perception/campaign_objects_gmm.json
train_frames: 150
