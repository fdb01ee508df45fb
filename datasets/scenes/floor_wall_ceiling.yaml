# Two concave transitions: floor -> wall -> ceiling, as in a ship's hold or a box girder. Floor top face z = 0;
# wall face x = 1.5 (normal -x) from the floor up to z = 1.6; ceiling lower face z = 1.6 (normal -z) over x < 1.5.
# Start on the floor 0.75 m before the wall (base), goal on the ceiling 0.5 m from the wall.
format: 1
name: floor_wall_ceiling
description: steel floor, wall and ceiling meeting at two concave 90 degree edges, from the floor up the wall onto the ceiling
gravity: [0.0, 0.0, -9.81]
solids:
  - name: floor   # x from -0.5 to 1.52
    shape: box
    center: [0.51, 0.0, -0.01]
    size: [2.02, 3.0, 0.02]
    material: steel
  - name: wall
    shape: box
    center: [1.51, 0.0, 0.8]
    size: [0.02, 3.0, 1.6]
    material: steel
  - name: ceiling   # x from -0.5 to 1.52, over the wall's top
    shape: box
    center: [0.51, 0.0, 1.61]
    size: [2.02, 3.0, 0.02]
    material: steel
stances:
  start:
    base_position: [0.75, 0.0, 0.12]
    base_rpy_deg: [0.0, 0.0, 0.0]
    feet:
      LF: [1.06, 0.31, 0.0]
      RF: [1.06, -0.31, 0.0]
      LH: [0.44, 0.31, 0.0]
      RH: [0.44, -0.31, 0.0]
goals:
  on_ceiling:
    base_position: [1.0, 0.0, 1.48]
    base_normal: [0.0, 0.0, -1.0]
    tolerance_m: 0.10
