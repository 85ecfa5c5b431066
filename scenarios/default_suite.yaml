# The default campaign (`pickbench run` with no arguments, the README's main command): single
# objects of each primitive at random places, the cluttered pile, and two rounds of clearing
# a bin. A few minutes on 2 cores. Scenario paths are relative to this file.
name: default
description: single objects, a cluttered pile and bin clearing with the default planner
seed: 1
trials: 12
planners: [oracle]
scenarios:
  - {file: single_box.yaml, min_success: 0.8}
  - {file: single_cylinder.yaml, min_success: 0.8}
  - {file: single_sphere.yaml, min_success: 0.8}
  # The oracle knows nothing of the neighbours: no threshold in clutter for it.
  - {file: clutter.yaml}
  - {file: clutter_declutter.yaml, trials: 2}
