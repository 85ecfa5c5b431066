# A box and a ball: the smallest object library for perception-suite tests.
name: two_objects
seed: 3
placement: {mode: drop, drop_height: 0.02, settle_time: 4.0}
objects:
  - {name: soap, shape: box, size: [0.095, 0.065, 0.035], mass: 0.12, color: [0.30, 0.55, 0.90]}
  - {name: ball, shape: sphere, radius: 0.035, mass: 0.10, color: [0.90, 0.40, 0.10]}
