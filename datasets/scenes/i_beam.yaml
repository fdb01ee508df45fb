# Structural beam. Bottom flange z 0..0.03, web (0.02 thick, 1.2 m tall, centred on y = 0), top flange z 1.23..1.26,
# both flanges 0.8 m wide; the feet of the 0.62 m stance keep 0.09 m from the flange edges. The web side y = +0.01
# is a wall under the flange's 0.39 m overhang: the body stands 0.22 m off it.
format: 1
name: i_beam
description: 5 m steel plate girder (I-beam) lying on the floor, walking along the 0.8 m top flange or along the 1.2 m web
gravity: [0.0, 0.0, -9.81]
solids:
  - name: bottom_flange
    shape: box
    center: [2.5, 0.0, 0.015]
    size: [5.0, 0.8, 0.03]
    material: steel
  - name: web
    shape: box
    center: [2.5, 0.0, 0.63]
    size: [5.0, 0.02, 1.2]
    material: steel
  - name: top_flange
    shape: box
    center: [2.5, 0.0, 1.245]
    size: [5.0, 0.8, 0.03]
    material: steel
  - name: floor
    shape: box
    center: [2.5, 0.0, -0.01]
    size: [7.0, 3.0, 0.02]
    material: concrete
stances:
  start:   # on the top flange
    base_position: [0.5, 0.0, 1.38]
    base_rpy_deg: [0.0, 0.0, 0.0]
    feet:
      LF: [0.81, 0.31, 1.26]
      RF: [0.81, -0.31, 1.26]
      LH: [0.19, 0.31, 1.26]
      RH: [0.19, -0.31, 1.26]
  on_web:   # on the web's +y side, facing +x
    base_position: [0.5, 0.13, 0.63]
    base_rpy_deg: [-90.0, 0.0, 0.0]
    feet:
      LF: [0.81, 0.01, 0.32]
      RF: [0.81, 0.01, 0.94]
      LH: [0.19, 0.01, 0.32]
      RH: [0.19, 0.01, 0.94]
goals:
  along_top_flange:
    base_position: [4.0, 0.0, 1.38]
    base_normal: [0.0, 0.0, 1.0]
    tolerance_m: 0.10
  along_web:
    base_position: [3.0, 0.13, 0.63]
    base_normal: [0.0, 1.0, 0.0]
    tolerance_m: 0.10
