# The default campaign (`pickbench run` with no arguments, the README's main command): single
# objects of each primitive at random places, the cluttered pile, and two rounds of clearing
# a bin. A few minutes on 2 cores. Scenario paths are relative to this file.
name: default
description: single objects, a cluttered pile and bin clearing with the default planner
seed: 1
trials: 12
# gmm_handles (the GMM grasp-handle pipeline, from the frame only) against the oracle (the
# truth): the same seeded scenes for both, so summary.md pairs them (McNemar).
planners: [gmm_handles, oracle]
scenarios:
  # Thresholds hold for both planners; gmm_handles measured 80-100 % on single objects.
  - {file: single_box.yaml, min_success: 0.6}
  - {file: single_cylinder.yaml, min_success: 0.6}
  - {file: single_sphere.yaml, min_success: 0.6}
  # Neither planner models the neighbours well enough yet: no threshold in clutter.
  - {file: clutter.yaml}
  - {file: clutter_declutter.yaml, trials: 2}
