# Vertical climbing. The wall's face is the plane x = 0 with its normal -x; the robot faces up (body x = +z).
# The goal is 3 m up: a 60 s climb at the published MPC wall speed of 0.033 m/s covers 2 m.
format: 1
name: wall
description: vertical steel wall 4 m wide and 6 m tall, climbing 3 m straight up from 1 m above the floor
gravity: [0.0, 0.0, -9.81]
solids:
  - name: wall
    shape: box
    center: [0.01, 0.0, 3.0]
    size: [0.02, 4.0, 6.0]
    material: steel
  - name: floor   # not magnetic: the robot starts on the wall
    shape: box
    center: [-1.5, 0.0, -0.01]
    size: [3.0, 4.0, 0.02]
    material: concrete
stances:
  start:
    base_position: [-0.12, 0.0, 1.0]
    base_rpy_deg: [0.0, -90.0, 0.0]
    feet:
      LF: [0.0, 0.31, 1.31]
      RF: [0.0, -0.31, 1.31]
      LH: [0.0, 0.31, 0.69]
      RH: [0.0, -0.31, 0.69]
goals:
  top:
    base_position: [-0.12, 0.0, 4.0]
    base_normal: [-1.0, 0.0, 0.0]
    tolerance_m: 0.10
  near:   # a short first test
    base_position: [-0.12, 0.0, 1.6]
    base_normal: [-1.0, 0.0, 0.0]
    tolerance_m: 0.10
