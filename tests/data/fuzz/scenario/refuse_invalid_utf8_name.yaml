objects:
  - {name: café, shape: sphere, radius: 0.03, pose: {xyz: [0, 0, 0.03]}}
