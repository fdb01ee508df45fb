# Concave transition wall -> floor. Wall face x = 1.5 (normal -x) standing on the floor (top face z = 0).
# Start on the wall with the base 0.7 m above the floor facing down (body x = -z), goal on the floor 0.5 m out.
format: 1
name: wall_to_ground
description: steel wall meeting a steel floor at a concave 90 degree edge, climbing down the wall onto the floor
gravity: [0.0, 0.0, -9.81]
solids:
  - name: floor   # x from -1.0 to 1.52
    shape: box
    center: [-0.24, 0.0, -0.01]
    size: [3.52, 3.0, 0.02]
    material: steel
  - name: wall
    shape: box
    center: [1.51, 0.0, 1.25]
    size: [0.02, 3.0, 2.5]
    material: steel
stances:
  start:
    base_position: [1.38, 0.0, 0.7]
    base_rpy_deg: [0.0, 90.0, 180.0]
    feet:
      LF: [1.5, -0.31, 0.39]
      RF: [1.5, 0.31, 0.39]
      LH: [1.5, -0.31, 1.01]
      RH: [1.5, 0.31, 1.01]
goals:
  on_floor:
    base_position: [1.0, 0.0, 0.12]
    base_normal: [0.0, 0.0, 1.0]
    tolerance_m: 0.10
