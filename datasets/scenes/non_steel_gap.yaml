# Non-magnetic strips across a climb. Wall face x = 0 (normal -x), flush plates: steel, wood z 1.60..1.72, steel,
# aluminium z 2.60..3.10, steel. On a wall a foot on wood or aluminium holds nothing, so each strip must be stepped
# over: 0.12 m fits in a step (about 0.3 m), 0.5 m does not. `across_wood` is reachable, `across_aluminium` is not.
format: 1
name: non_steel_gap
description: steel wall crossed by a 0.12 m wood strip (steppable) and, higher up, a 0.5 m aluminium strip (too wide to step over)
gravity: [0.0, 0.0, -9.81]
solids:
  - name: steel_1
    shape: box
    center: [0.01, 0.0, 0.8]
    size: [0.02, 4.0, 1.6]
    material: steel
  - name: wood_strip
    shape: box
    center: [0.01, 0.0, 1.66]
    size: [0.02, 4.0, 0.12]
    material: wood
  - name: steel_2
    shape: box
    center: [0.01, 0.0, 2.16]
    size: [0.02, 4.0, 0.88]
    material: steel
  - name: aluminium_strip
    shape: box
    center: [0.01, 0.0, 2.85]
    size: [0.02, 4.0, 0.5]
    material: aluminium
  - name: steel_3
    shape: box
    center: [0.01, 0.0, 3.8]
    size: [0.02, 4.0, 1.4]
    material: steel
  - name: floor
    shape: box
    center: [-1.5, 0.0, -0.01]
    size: [3.0, 4.0, 0.02]
    material: concrete
stances:
  start:
    base_position: [-0.12, 0.0, 0.9]
    base_rpy_deg: [0.0, -90.0, 0.0]
    feet:
      LF: [0.0, 0.31, 1.21]
      RF: [0.0, -0.31, 1.21]
      LH: [0.0, 0.31, 0.59]
      RH: [0.0, -0.31, 0.59]
goals:
  across_wood:   # reachable: between the strips
    base_position: [-0.12, 0.0, 2.15]
    base_normal: [-1.0, 0.0, 0.0]
    tolerance_m: 0.10
  across_aluminium:   # unreachable: beyond a 0.5 m non-magnetic strip
    base_position: [-0.12, 0.0, 3.6]
    base_normal: [-1.0, 0.0, 0.0]
    tolerance_m: 0.10
