# Concave transition wall -> ceiling. Wall face x = 0 (normal -x) up to z = 2.5; ceiling lower face z = 2.5
# (normal -z) over x < 0. Start on the wall 0.65 m below the edge facing up, goal on the ceiling 0.5 m from it.
format: 1
name: wall_to_ceiling
description: vertical steel wall meeting a steel ceiling at a concave 90 degree edge, climbing from the wall onto the ceiling
gravity: [0.0, 0.0, -9.81]
solids:
  - name: wall
    shape: box
    center: [0.01, 0.0, 1.25]
    size: [0.02, 3.0, 2.5]
    material: steel
  - name: ceiling   # x from -1.5 to 0.02, over the wall's top
    shape: box
    center: [-1.49, 0.0, 2.51]
    size: [3.02, 3.0, 0.02]
    material: steel
  - name: floor
    shape: box
    center: [-1.5, 0.0, -0.01]
    size: [3.0, 3.0, 0.02]
    material: concrete
stances:
  start:
    base_position: [-0.12, 0.0, 1.85]
    base_rpy_deg: [0.0, -90.0, 0.0]
    feet:
      LF: [0.0, 0.31, 2.16]
      RF: [0.0, -0.31, 2.16]
      LH: [0.0, 0.31, 1.54]
      RH: [0.0, -0.31, 1.54]
goals:
  on_ceiling:
    base_position: [-0.5, 0.0, 2.38]
    base_normal: [0.0, 0.0, -1.0]
    tolerance_m: 0.10
