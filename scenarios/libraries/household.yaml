# The household object library: the nine items of the GMM grasp-handle paper's own dataset
# (as in scenarios/household.yaml, fixed sizes and colours, so that the shipped models of
# models/perception/household_gmm.json serve them) and 33 more household objects whose sizes,
# colours and masses are drawn per scene from the ranges below. Three are concave meshes
# (models/objects/*.obj, one convex part per piece). Keys: scenarios/README.md, "Object
# libraries". Every object fits the RG2 (110 mm opening) across at least one of its sides.
name: household
description: nine items of Kundu et al.'s dataset and 33 household objects with seeded sizes and colours
objects:
  # --- the paper's nine (fixed) ---
  - {name: toothpaste, shape: box, size: [0.16, 0.045, 0.040], mass: 0.12, material: cardboard,
     color: [0.92, 0.92, 0.95], texture: {type: stripes, color2: [0.85, 0.10, 0.10], scale: 2}}
  - {name: soap, shape: box, size: [0.095, 0.065, 0.035], mass: 0.12, material: cardboard, color: [0.30, 0.55, 0.90]}
  - {name: tissues, shape: box, size: [0.12, 0.085, 0.085], mass: 0.10, material: cardboard,
     color: [0.95, 0.75, 0.30], texture: {type: checker, color2: [0.95, 0.95, 0.85], scale: 2}}
  - {name: bulb, shape: box, size: [0.065, 0.065, 0.11], mass: 0.08, material: cardboard, color: [0.20, 0.65, 0.30]}
  - {name: creamer, shape: cylinder, radius: 0.040, height: 0.14, mass: 0.35, material: plastic, color: [0.55, 0.30, 0.15]}
  - {name: coffee, shape: cylinder, radius: 0.045, height: 0.10, mass: 0.30, material: metal,
     color: [0.85, 0.20, 0.20], texture: {type: stripes, color2: [0.15, 0.15, 0.15], scale: 1}}
  - {name: glue, shape: cylinder, radius: 0.025, height: 0.12, mass: 0.15, material: plastic, color: [0.95, 0.95, 0.40]}
  - {name: black_ball, shape: sphere, radius: 0.035, mass: 0.10, material: rubber, color: [0.12, 0.12, 0.14]}
  - {name: red_green_ball, shape: sphere, radius: 0.040, mass: 0.12, material: rubber,
     color: [0.85, 0.15, 0.15], texture: {type: checker, color2: [0.15, 0.70, 0.20], scale: 2}}

  # --- boxes: packaging (cardboard, density of a filled carton) ---
  - {name: cereal_box, shape: box, size: [0.19, 0.06, 0.26], density: 150, material: cardboard, size_scale: [0.75, 0.9],
     colors: [[0.85, 0.55, 0.10], [0.20, 0.45, 0.80], [0.80, 0.20, 0.20]], color_jitter: 0.05}
  - {name: tea_box, shape: box, size: [0.13, 0.075, 0.065], density: 250, material: cardboard, size_scale: [0.9, 1.1],
     size_jitter: 0.05, colors: [[0.15, 0.45, 0.25], [0.60, 0.15, 0.45], [0.90, 0.80, 0.60]], color_jitter: 0.04}
  - {name: pasta_box, shape: box, size: [0.20, 0.075, 0.045], density: 300, material: cardboard, size_scale: [0.85, 1.0],
     colors: [[0.10, 0.25, 0.65], [0.95, 0.85, 0.20]], color_jitter: 0.04,
     texture: {type: stripes, color2: [0.95, 0.95, 0.95], scale: 1}}
  - {name: matchbox, shape: box, size: [0.055, 0.036, 0.016], mass_range: [0.02, 0.04], material: cardboard,
     size_scale: [0.9, 1.2], colors: [[0.85, 0.15, 0.10], [0.95, 0.80, 0.15]], color_jitter: 0.05}
  - {name: butter, shape: box, size: [0.095, 0.065, 0.035], density: 900, material: plastic, size_scale: [0.9, 1.05],
     colors: [[0.95, 0.90, 0.45]], color_jitter: 0.05}
  - {name: sponge, shape: box, size: [0.10, 0.07, 0.03], mass_range: [0.01, 0.03], material: rubber, size_scale: [0.85, 1.15],
     size_jitter: 0.08, colors: [[0.95, 0.85, 0.15], [0.20, 0.70, 0.30], [0.90, 0.40, 0.60]], color_jitter: 0.05}
  - {name: book, shape: box, size: [0.21, 0.15, 0.03], density: 700, material: cardboard, size_scale: [0.7, 0.9],
     size_jitter: 0.05, colors: [[0.55, 0.10, 0.10], [0.10, 0.20, 0.45], [0.15, 0.35, 0.20], [0.85, 0.85, 0.80]],
     color_jitter: 0.05}
  - {name: phone_box, shape: box, size: [0.17, 0.09, 0.05], density: 350, material: cardboard, size_scale: [0.9, 1.05],
     colors: [[0.95, 0.95, 0.95], [0.12, 0.12, 0.14]], color_jitter: 0.02}
  - {name: dice, shape: box, size: [0.03, 0.03, 0.03], mass_range: [0.01, 0.03], material: plastic, size_scale: [0.8, 1.3],
     colors: [[0.90, 0.10, 0.10], [0.95, 0.95, 0.95], [0.10, 0.50, 0.90]], color_jitter: 0.03,
     texture: {type: checker, color2: [0.1, 0.1, 0.1], scale: 3}}
  - {name: brick_toy, shape: box, size: [0.064, 0.032, 0.024], mass_range: [0.01, 0.03], material: plastic,
     size_scale: [1.0, 1.5], colors: [[0.85, 0.10, 0.10], [0.10, 0.35, 0.80], [0.95, 0.80, 0.10], [0.15, 0.60, 0.25]]}
  - {name: eraser, shape: box, size: [0.06, 0.022, 0.012], mass_range: [0.01, 0.02], material: rubber,
     size_scale: [0.9, 1.3], colors: [[0.95, 0.95, 0.95], [0.90, 0.45, 0.55]], color_jitter: 0.03}
  - {name: juice_carton, shape: box, size: [0.065, 0.065, 0.19], density: 600, material: cardboard, size_scale: [0.85, 1.0],
     colors: [[0.95, 0.60, 0.10], [0.85, 0.20, 0.30], [0.40, 0.70, 0.20]], color_jitter: 0.04,
     texture: {type: stripes, color2: [0.95, 0.95, 0.95], scale: 1}}

  # --- cylinders: cans, bottles, jars, tubes ---
  - {name: soda_can, shape: cylinder, radius: 0.033, height: 0.122, mass_range: [0.30, 0.37], material: metal,
     colors: [[0.80, 0.10, 0.10], [0.15, 0.35, 0.75], [0.75, 0.75, 0.78], [0.20, 0.60, 0.25]], color_jitter: 0.04}
  - {name: tuna_can, shape: cylinder, radius: 0.043, height: 0.04, mass_range: [0.15, 0.20], material: metal,
     size_scale: [0.9, 1.1], colors: [[0.70, 0.70, 0.72], [0.20, 0.35, 0.70]], color_jitter: 0.03}
  - {name: soup_can, shape: cylinder, radius: 0.037, height: 0.10, mass_range: [0.35, 0.45], material: metal,
     size_scale: [0.95, 1.05], colors: [[0.85, 0.15, 0.15]], color_jitter: 0.03,
     texture: {type: stripes, color2: [0.95, 0.95, 0.95], scale: 1}}
  - {name: water_bottle, shape: cylinder, radius: 0.032, height: 0.20, mass_range: [0.3, 0.5], material: plastic,
     size_scale: [0.85, 1.0], colors: [[0.55, 0.75, 0.95], [0.80, 0.90, 0.95]], color_jitter: 0.03}
  - {name: spice_jar, shape: cylinder, radius: 0.022, height: 0.09, mass_range: [0.06, 0.12], material: glass,
     size_scale: [0.9, 1.15], colors: [[0.60, 0.30, 0.10], [0.85, 0.60, 0.15], [0.30, 0.45, 0.15]], color_jitter: 0.04}
  - {name: jam_jar, shape: cylinder, radius: 0.036, height: 0.085, mass_range: [0.3, 0.45], material: glass,
     size_scale: [0.9, 1.1], colors: [[0.60, 0.10, 0.20], [0.85, 0.45, 0.10]], color_jitter: 0.04}
  - {name: pill_bottle, shape: cylinder, radius: 0.02, height: 0.07, mass_range: [0.02, 0.06], material: plastic,
     size_scale: [0.9, 1.2], colors: [[0.90, 0.55, 0.10], [0.95, 0.95, 0.95]], color_jitter: 0.03}
  - {name: marker, shape: cylinder, radius: 0.009, height: 0.13, mass_range: [0.01, 0.02], material: plastic,
     size_scale: [0.9, 1.1], colors: [[0.10, 0.10, 0.10], [0.80, 0.10, 0.10], [0.10, 0.30, 0.80], [0.10, 0.60, 0.20]]}
  - {name: candle, shape: cylinder, radius: 0.03, height: 0.08, density: 900, material: plastic, size_scale: [0.8, 1.2],
     size_jitter: 0.1, colors: [[0.95, 0.93, 0.85], [0.85, 0.20, 0.25]], color_jitter: 0.03}
  - {name: paper_cup, shape: cylinder, radius: 0.04, height: 0.09, mass_range: [0.01, 0.02], material: cardboard,
     size_scale: [0.9, 1.1], colors: [[0.95, 0.95, 0.95]], texture: {type: stripes, color2: [0.20, 0.45, 0.80], scale: 1}}
  - {name: shampoo, shape: cylinder, radius: 0.03, height: 0.17, mass_range: [0.25, 0.40], material: plastic,
     size_scale: [0.85, 1.0], colors: [[0.20, 0.60, 0.80], [0.90, 0.85, 0.30], [0.85, 0.40, 0.70]], color_jitter: 0.04}

  # --- spheres: balls and fruit ---
  - {name: tennis_ball, shape: sphere, radius: 0.033, mass_range: [0.056, 0.059], material: rubber,
     colors: [[0.80, 0.90, 0.15]], color_jitter: 0.04}
  - {name: orange, shape: sphere, radius: 0.037, density: 950, material: rubber, size_scale: [0.9, 1.15],
     colors: [[0.95, 0.50, 0.05]], color_jitter: 0.05}
  - {name: apple, shape: sphere, radius: 0.036, density: 800, material: rubber, size_scale: [0.9, 1.1],
     colors: [[0.75, 0.10, 0.10], [0.55, 0.75, 0.20], [0.90, 0.75, 0.20]], color_jitter: 0.05}
  - {name: ping_pong_ball, shape: sphere, radius: 0.02, mass_range: [0.0027, 0.003], material: plastic,
     colors: [[0.98, 0.98, 0.98], [0.95, 0.55, 0.10]]}
  - {name: golf_ball, shape: sphere, radius: 0.0214, mass_range: [0.045, 0.046], material: plastic,
     colors: [[0.97, 0.97, 0.95]]}
  - {name: stress_ball, shape: sphere, radius: 0.032, mass_range: [0.02, 0.04], material: rubber, size_scale: [0.9, 1.15],
     colors: [[0.20, 0.50, 0.90], [0.90, 0.30, 0.50], [0.95, 0.80, 0.10]], color_jitter: 0.05}
  - {name: yarn_ball, shape: sphere, radius: 0.04, mass_range: [0.04, 0.08], material: rubber, size_scale: [0.85, 1.1],
     colors: [[0.60, 0.20, 0.50], [0.20, 0.40, 0.70], [0.85, 0.85, 0.80]], color_jitter: 0.05,
     texture: {type: stripes, color2: [0.95, 0.95, 0.95], scale: 4}}

  # --- concave meshes: one convex collision part per piece of the file ---
  - {name: mug, shape: mesh, mesh: ../../models/objects/mug.obj, collision: {mode: submeshes}, mass_range: [0.25, 0.35],
     material: glass, size_scale: [0.9, 1.05], colors: [[0.95, 0.95, 0.92], [0.20, 0.40, 0.75], [0.80, 0.25, 0.20]],
     color_jitter: 0.03}
  - {name: tape_roll, shape: mesh, mesh: ../../models/objects/tape_roll.obj, collision: {mode: submeshes},
     mass_range: [0.08, 0.15], material: plastic, size_scale: [0.9, 1.05], colors: [[0.85, 0.75, 0.50], [0.25, 0.25, 0.28]],
     color_jitter: 0.03}
  - {name: bracket, shape: mesh, mesh: ../../models/objects/bracket.obj, collision: {mode: submeshes},
     density: 2700, material: metal, size_scale: [0.9, 1.3], colors: [[0.70, 0.72, 0.75]], color_jitter: 0.03}
