# Robot configuration of the reference robot: a 12-DOF insect-style magnetic climbing quadruped, after ETH Zürich's
# Magnecko (Leuthard et al., "Magnecko: Design and Control of a Quadrupedal Magnetic Climbing Robot", arXiv 2504.13672).
# (P) = published value. (A) = assumption: the paper's dimension drawing is not available, so these are chosen to be
# consistent with the published masses, workspace and gait, and are meant to be changed.
format: 1
name: magnecko

body:
  mass_kg: 4.3                    # (A) body with battery, computer, IMU, camera and motor controllers
  size_m: [0.30, 0.30, 0.10]      # (A) length, width, height
  hip_offset_m: [0.13, 0.13]      # (A) hips at the corners (±x, ±y) in the base plane
  hip_zero_yaw_deg: 45            # (A) each hip's zero yaw points diagonally outwards
  nominal_height_m: 0.12          # (A) base plane (hip joints) above the surface at the nominal stance
  nominal_stance_m: [0.62, 0.62]  # (A) feet on a square of this size at the nominal stance
  total_mass_kg: 11.3             # (P) incl. battery; checked against the sum of the parts (1 %)

leg:
  coxa_length_m: 0.07             # (A) hip yaw axis to hip pitch axis
  femur_length_m: 0.20            # (A)
  tibia_length_m: 0.20            # (A) knee to ankle centre
  foot_length_m: 0.06             # (A) ankle centre to magnet face
  link_mass_kg: 0.02              # (A) femur + tibia structure, beyond the three actuators (leg total 1.55 kg)
  foot_mass_kg: 0.2               # (A) passive ankle, EPM and friction ring
  joint_limits_deg:               # (A) wide range of motion
    hip_yaw: [-80, 80]
    hip_pitch: [-100, 100]
    knee: [-150, 150]
  ankle:
    tilt_limit_deg: 45            # (P) universal joint
    bearing_limit_deg: 90         # (P) rotation bearing
    centring_stiffness_Nm_per_rad: 0.5  # (A) springs re-centre the foot in swing
    # (A) In swing the springs hold the foot along the tibia, so a foot lands on its pad's edge,
    # tilted by the ankle tilt of its touchdown posture, and the controller rolls the pad flat
    # about that edge (core/pad_landing.h); the planner and the checker keep every touchdown
    # within this. A press along the normal alone flattens a pad only below its flip angle
    # atan(pad_radius_m / foot_length_m) = 26.6 deg, and no corner plan exists below about
    # 35 deg (the four stored corners, seeds 1-3: 12/12 plans at 40, 5/12 at 35, 2/12 at 30).
    landing_tilt_limit_deg: 40
  # (A) Joints are planned this far inside their limits, where the MPC's joint barrier starts.
  joint_limit_margin_deg: 3
  collision:                      # (A) the simulator's and the planner's collision shapes
    femur_radius_m: 0.02          # capsule hip pitch -> knee
    tibia_radius_m: 0.015         # capsule knee -> ankle; the actuators are spheres of
                                  # actuator.diameter_m at the hip pitch and knee joints
    clearance_m: 0.01             # (A) the planner and the checker keep the shapes this much further from
                                  # the structure than their radii (a walk follows its plan to about 1 cm)

actuator:                         # (P) maxon DT 50 M, single-stage compound planetary 18:1
  peak_torque_Nm: 40
  max_speed_rpm: 100
  gear_ratio: 18
  mass_kg: 0.51
  diameter_m: 0.074
  length_m: 0.055

magnet:                           # (P) OpenGrab EPM v3, custom electronics, preloaded friction ring
  switch_on_s: 0.18
  switch_off_s: 0.35
  pulses_for_full_force: 2
  touchdown_press_N: 20           # (A) a landed pad is pressed this hard along its normal until its magnet
                                  # holds (the MPC's touchdown bound); the planner and the checker hold each
                                  # landing stance with it and without that magnet (docs/PLANNER.md)
  max_adhesion_N: 380             # bare magnet on flat S235JR steel
  normal_hold_N: 280              # with the friction ring
  lateral_hold_N: 160             # with the friction ring; friction coefficient = 160 / 280
  pad_radius_m: 0.03              # (A) magnet face with its friction ring (the simulator: a disc on 8 rim contacts); the
                                  # planner rates a foothold by the lowest adhesion under the whole pad
  pad_overhang_m: 0.01            # (A) the planner and the checker let a pad hang at most this far over
                                  # the edge of the face it stands on: a pad on a bar narrower than
                                  # itself (a ship rib's top) rolls off it
  status_period_s: 0.5            # uavcan.equipment.hardpoint.Status
  dronecan_command_id: 1070       # uavcan.equipment.hardpoint.Command
  dronecan_status_id: 1071

adhesion:                         # (A) fraction of normal_hold_N per material and condition
  materials:
    steel: 1.0
    painted_steel: 0.7            # coating is an air gap
    stainless: 0.4                # austenitic grades are barely magnetic; ferritic ones hold
    aluminium: 0.0
    concrete: 0.0
    wood: 0.0
  conditions:
    rust: 0.5
    paint: 0.7
    dirt: 0.6
    crack: 0.3
    weld_seam: 0.5
  # EPM force ~ exp(-gap / gap_decay_m), the mean air gap taken as the surface's RMS roughness. Chosen so that the
  # roughness the simulated camera gives each condition (config/d435.yaml) predicts about that condition's factor.
  gap_decay_m: 0.003
  tilt_exponent: 4                # residual tilt of the face on the patch: cos(tilt)^4

sensors:
  imu:                            # (P) VectorNav VN-100, the published robot's IMU; figures of its datasheet
    rate_hz: 800                  # (P) IMU rate; the driver reads the samples integrated over each control tick
    gyro_noise_density_deg_s_sqrt_hz: 0.0035  # (P)
    gyro_bias_instability_deg_h: 10           # (P) in-run bias stability
    gyro_bias_random_walk_deg_s2_sqrt_hz: 0.00005  # (A) not on the datasheet
    gyro_turn_on_bias_deg_s: 0.05             # (A) residual after the factory calibration
    accel_noise_density_mg_sqrt_hz: 0.14      # (P)
    accel_bias_instability_mg: 0.04           # (P) in-run bias stability
    accel_bias_random_walk_mg_s_sqrt_hz: 0.001  # (A) not on the datasheet
    accel_turn_on_bias_mg: 2                  # (A) residual after the factory calibration
    bias_correlation_time_s: 100              # (A) of the in-run bias (Gauss-Markov)
  encoders:                       # (A) an absolute encoder on each motor shaft, before the 18:1 gearbox
    bits_per_motor_turn: 14       # (A)
    velocity_noise_rad_s: 0.005   # (A) the drive's velocity estimate at the joint
  joint_torque:                   # (A) estimated from the motor's phase current (the published controller
                                  # derives contact forces from joint torques)
    noise_Nm: 0.3                 # (A) white, at the joint
    gain_error: 0.05              # (A) torque constant and gearbox efficiency, per joint, fixed in a run

camera:                           # (P) Intel RealSense D435 on top of the body, front-facing
  config: d435.yaml               # relative to this file
  position_m: [0.16, 0.0, 0.08]   # (A) optical centre in the base frame
  pitch_down_deg: 20              # (A) forward and down at the surface ahead, its view to 9° above the horizon (docs/AUTONOMY.md)
