# Stiffened hull plating. The plate's top face is z = 0; transverse flat bars (60 mm tall, 12 mm thick) stand at
# x = 1, 2, 3 m between longitudinal girders (0.2 m tall) at y = +-1.2 m; weld seams on the plate beside each bar.
# The robot steps over each bar (feet swing over 60 mm; the belly is about 70 mm above the plate).
format: 1
name: ship_hull_ribs
description: ship inner-bottom plate with 60 mm flat-bar stiffeners every 1 m across the path, between two longitudinal girders
gravity: [0.0, 0.0, -9.81]
solids:
  - name: hull_plate   # top face z = 0; weld seams beside the bars where a straight walk's feet land
    shape: box
    center: [2.0, 0.0, -0.0075]
    size: [6.0, 3.0, 0.015]
    material: steel
    patches:
      - {center: [0.974, -0.31, 0.0], radius: 0.04, condition: weld_seam}
      - {center: [0.974, 0.31, 0.0], radius: 0.04, condition: weld_seam}
      - {center: [1.026, -0.31, 0.0], radius: 0.04, condition: weld_seam}
      - {center: [1.026, 0.31, 0.0], radius: 0.04, condition: weld_seam}
      - {center: [1.974, -0.31, 0.0], radius: 0.04, condition: weld_seam}
      - {center: [1.974, 0.31, 0.0], radius: 0.04, condition: weld_seam}
      - {center: [2.026, -0.31, 0.0], radius: 0.04, condition: weld_seam}
      - {center: [2.026, 0.31, 0.0], radius: 0.04, condition: weld_seam}
      - {center: [2.974, -0.31, 0.0], radius: 0.04, condition: weld_seam}
      - {center: [2.974, 0.31, 0.0], radius: 0.04, condition: weld_seam}
      - {center: [3.026, -0.31, 0.0], radius: 0.04, condition: weld_seam}
      - {center: [3.026, 0.31, 0.0], radius: 0.04, condition: weld_seam}
  - name: rib_1   # flat bar 60 x 12 mm between the girders
    shape: box
    center: [1.0, 0.0, 0.03]
    size: [0.012, 2.388, 0.06]
    material: steel
  - name: rib_2   # flat bar 60 x 12 mm between the girders
    shape: box
    center: [2.0, 0.0, 0.03]
    size: [0.012, 2.388, 0.06]
    material: steel
  - name: rib_3   # flat bar 60 x 12 mm between the girders
    shape: box
    center: [3.0, 0.0, 0.03]
    size: [0.012, 2.388, 0.06]
    material: steel
  - name: side_girder_left   # longitudinal girders bounding the bay
    shape: box
    center: [2.0, 1.2, 0.1]
    size: [6.0, 0.012, 0.2]
    material: steel
  - name: side_girder_right
    shape: box
    center: [2.0, -1.2, 0.1]
    size: [6.0, 0.012, 0.2]
    material: steel
stances:
  start:
    base_position: [0.3, 0.0, 0.12]
    base_rpy_deg: [0.0, 0.0, 0.0]
    feet:
      LF: [0.61, 0.31, 0.0]
      RF: [0.61, -0.31, 0.0]
      LH: [-0.01, 0.31, 0.0]
      RH: [-0.01, -0.31, 0.0]
goals:
  before_first_rib:   # no bar to cross
    base_position: [0.6, 0.0, 0.12]
    base_normal: [0.0, 0.0, 1.0]
    tolerance_m: 0.10
  across_ribs:
    base_position: [3.6, 0.0, 0.12]
    base_normal: [0.0, 0.0, 1.0]
    tolerance_m: 0.10
