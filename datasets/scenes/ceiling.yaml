# Inverted walking. The plate's lower face is z = 2.5 with its normal -z; the robot hangs below it (body z = -z).
# The goal is 4.5 m away: a 60 s walk at the published MPC ceiling speed of 0.058 m/s covers 3.5 m.
format: 1
name: ceiling
description: horizontal steel ceiling plate 8 m x 3 m, 2.5 m above a concrete floor, walking 4.5 m upside down
gravity: [0.0, 0.0, -9.81]
solids:
  - name: ceiling
    shape: box
    center: [2.0, 0.0, 2.51]
    size: [8.0, 3.0, 0.02]
    material: steel
  - name: floor
    shape: box
    center: [2.0, 0.0, -0.01]
    size: [8.0, 3.0, 0.02]
    material: concrete
stances:
  start:
    base_position: [-0.5, 0.0, 2.38]
    base_rpy_deg: [180.0, 0.0, 0.0]
    feet:
      LF: [-0.19, -0.31, 2.5]
      RF: [-0.19, 0.31, 2.5]
      LH: [-0.81, -0.31, 2.5]
      RH: [-0.81, 0.31, 2.5]
goals:
  far_end:
    base_position: [4.0, 0.0, 2.38]
    base_normal: [0.0, 0.0, -1.0]
    tolerance_m: 0.10
  near:   # a short first test
    base_position: [0.5, 0.0, 2.38]
    base_normal: [0.0, 0.0, -1.0]
    tolerance_m: 0.10
