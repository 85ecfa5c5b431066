# Authoring example (README "Authoring cluttered bins"): a mesh as users have it - the COLLADA
# duck of Debian's assimp-testmodels (tools/setup installs it), textured, concave, decomposed
# into convex parts at load - among four to six objects drawn from the household library.
name: duck_and_household
description: the assimp test models' duck among household objects drawn by the seed
placement: {mode: drop, drop_height: 0.02, settle_time: 4.0, rest_angular: 0.2}
objects:
  # assimp applies the file's <unit> (centimetres): 1.65 m long as authored, 7.4 cm at 0.045.
  - {name: duck, shape: mesh, mesh: /usr/share/assimp/models/Collada/duck.dae, scale: 0.045,
     collision: {mode: decompose, max_parts: 6}, mass: 0.12, color: [0.95, 0.8, 0.1], texture: {type: image}}
  - {from: household, count: [4, 6]}
target: duck
