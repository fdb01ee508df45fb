# Concave transition ceiling -> wall. Ceiling lower face z = 2.4 (normal -z) over x < 0; wall face x = 0
# (normal -x) below it. Start on the ceiling 0.7 m from the edge facing the wall, goal on the wall 0.5 m below it.
format: 1
name: ceiling_to_wall
description: steel ceiling meeting a steel wall at a concave 90 degree edge, walking upside down to the wall and climb down it
gravity: [0.0, 0.0, -9.81]
solids:
  - name: ceiling   # x from -1.5 to 0.02
    shape: box
    center: [-1.49, 0.0, 2.41]
    size: [3.02, 3.0, 0.02]
    material: steel
  - name: wall
    shape: box
    center: [0.01, 0.0, 1.2]
    size: [0.02, 3.0, 2.4]
    material: steel
  - name: floor
    shape: box
    center: [-1.5, 0.0, -0.01]
    size: [3.0, 3.0, 0.02]
    material: concrete
stances:
  start:
    base_position: [-0.7, 0.0, 2.28]
    base_rpy_deg: [180.0, 0.0, 0.0]
    feet:
      LF: [-0.39, -0.31, 2.4]
      RF: [-0.39, 0.31, 2.4]
      LH: [-1.01, -0.31, 2.4]
      RH: [-1.01, 0.31, 2.4]
goals:
  on_wall:
    base_position: [-0.12, 0.0, 1.9]
    base_normal: [-1.0, 0.0, 0.0]
    tolerance_m: 0.10
