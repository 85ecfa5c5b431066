# A can standing upright in the middle of the bin, placed explicitly (the same scene for
# every seed; only the lights and the depth noise follow the seed).
name: upright_can
description: one upright can at a known pose
seed: 1
objects:
  - name: green_can
    shape: cylinder
    radius: 0.033
    height: 0.12
    mass: 0.35
    color: [0.10, 0.60, 0.25]
    pose: {xyz: [0.02, 0.03, 0.06], rpy: [0, 0, 0]}
target: green_can
