# Imperfect steel. Wall face x = 0 (normal -x); condition patches (discs on the face) lie on and beside the direct
# path, so a planner that respects adhesion places feet between them.
format: 1
name: rusty_patches
description: corroded steel wall with rust, dirt, crack and paint patches scattered along a 2.5 m climb
gravity: [0.0, 0.0, -9.81]
solids:
  - name: wall
    shape: box
    center: [0.01, 0.0, 2.5]
    size: [0.02, 3.0, 5.0]
    material: steel
    patches:
      - {center: [0.0, 0.0, 1.5], radius: 0.12, condition: rust}
      - {center: [0.0, 0.35, 1.9], radius: 0.15, condition: rust}
      - {center: [0.0, -0.3, 2.1], radius: 0.1, condition: dirt}
      - {center: [0.0, 0.05, 2.6], radius: 0.2, condition: rust}
      - {center: [0.0, -0.4, 3.0], radius: 0.08, condition: crack}
      - {center: [0.0, 0.3, 3.2], radius: 0.12, condition: paint}
  - name: floor
    shape: box
    center: [-1.5, 0.0, -0.01]
    size: [3.0, 3.0, 0.02]
    material: concrete
stances:
  start:
    base_position: [-0.12, 0.0, 0.9]
    base_rpy_deg: [0.0, -90.0, 0.0]
    feet:
      LF: [0.0, 0.31, 1.21]
      RF: [0.0, -0.31, 1.21]
      LH: [0.0, 0.31, 0.59]
      RH: [0.0, -0.31, 0.59]
goals:
  top:
    base_position: [-0.12, 0.0, 3.4]
    base_normal: [-1.0, 0.0, 0.0]
    tolerance_m: 0.10
