objects:
  - {name: m, shape: mesh, mesh: /dev/zero, pose: {xyz: [0, 0, 0.05]}}
