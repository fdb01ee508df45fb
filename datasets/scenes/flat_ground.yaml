# Level walking. The goal is 10 m ahead: a 60 s walk at the published MPC ground speed of 0.15 m/s covers 9 m.
# Feet of the nominal stance: (+-0.31, +-0.31) in base x, y, on the plate's top face; base 0.12 m above it.
format: 1
name: flat_ground
description: 14 m x 4 m steel floor plate for a straight 10 m walk on level ground
gravity: [0.0, 0.0, -9.81]
solids:
  - name: floor
    shape: box
    center: [5.0, 0.0, -0.01]
    size: [14.0, 4.0, 0.02]
    material: steel
stances:
  start:
    base_position: [0.0, 0.0, 0.12]
    base_rpy_deg: [0.0, 0.0, 0.0]
    feet:
      LF: [0.31, 0.31, 0.0]
      RF: [0.31, -0.31, 0.0]
      LH: [-0.31, 0.31, 0.0]
      RH: [-0.31, -0.31, 0.0]
goals:
  far_end:
    base_position: [10.0, 0.0, 0.12]
    base_normal: [0.0, 0.0, 1.0]
    tolerance_m: 0.10
  near:   # a short first test
    base_position: [2.0, 0.0, 0.12]
    base_normal: [0.0, 0.0, 1.0]
    tolerance_m: 0.10
