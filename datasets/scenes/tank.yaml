# Curved steel. The tank's axis is the world z axis through (0, 0); the robot climbs its side at azimuth 180 deg
# (x = -4), facing up. Over the 0.62 m stance the side bows by 12 mm, so the feet are the nominal stance projected
# radially onto the cylinder; the base is 0.12 m out from the side along the radius.
format: 1
name: tank
description: steel storage tank, a vertical cylinder of radius 4 m and height 6 m, climbing 2 m up its curved side
gravity: [0.0, 0.0, -9.81]
solids:
  - name: tank
    shape: cylinder
    center: [0.0, 0.0, 3.0]
    radius: 4.0
    length: 6.0
    material: steel
  - name: floor
    shape: box
    center: [0.0, 0.0, -0.01]
    size: [12.0, 12.0, 0.02]
    material: concrete
stances:
  start:
    base_position: [-4.12, 0.0, 1.0]
    base_rpy_deg: [0.0, -90.0, 0.0]
    feet:
      LF: [-3.98804, 0.30907, 1.31]
      RF: [-3.98804, -0.30907, 1.31]
      LH: [-3.98804, 0.30907, 0.69]
      RH: [-3.98804, -0.30907, 0.69]
goals:
  up_the_side:
    base_position: [-4.12, 0.0, 3.0]
    base_normal: [-1.0, 0.0, 0.0]
    tolerance_m: 0.10
  around_the_side:   # 20 deg around, 0.5 m up
    base_position: [-3.87153, -1.40912, 1.5]
    base_normal: [-0.93969, -0.34202, 0.0]
    tolerance_m: 0.10
