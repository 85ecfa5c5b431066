? [a, b]
: 1
objects:
  - {name: a, shape: box, size: [0.05, 0.05, 0.05], pose: {xyz: [0, 0, 0.025]}}
