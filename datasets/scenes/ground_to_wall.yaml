# Concave transition floor -> wall. Floor top face z = 0; wall face x = 1.5 (normal -x), standing on the floor.
# Start 0.65 m before the edge (base), goal 0.5 m up the wall.
format: 1
name: ground_to_wall
description: steel floor meeting a steel wall at a concave 90 degree edge, walking up from the floor onto the wall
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
    base_position: [0.85, 0.0, 0.12]
    base_rpy_deg: [0.0, 0.0, 0.0]
    feet:
      LF: [1.16, 0.31, 0.0]
      RF: [1.16, -0.31, 0.0]
      LH: [0.54, 0.31, 0.0]
      RH: [0.54, -0.31, 0.0]
goals:
  on_wall:
    base_position: [1.38, 0.0, 0.5]
    base_normal: [-1.0, 0.0, 0.0]
    tolerance_m: 0.10
