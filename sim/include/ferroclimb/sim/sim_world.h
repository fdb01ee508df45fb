#pragma once
// SimWorld: the robot on a scene in MuJoCo, behind the same HardwareInterface as the real robot.
// The MuJoCo model is generated in code from the Scene (every solid, floors included, as a static
// box or cylinder) and the RobotModel (body, 12 actuated hinges with the geometry of LegKinematics,
// the passive 3-DOF ankles with centring springs, flat magnet pads). Every physics step runs the
// joints' motor-controller PIDs (torque and speed limits of the actuators) and the EPM model of
// each foot (switching times, pulses, adhesion scaled by material and condition), applied as MuJoCo
// adhesion actuators. docs/SIMULATION.md explains the model and its parameters.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "ferroclimb/core/legs.h"
#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/datasets/scene.h"
#include "ferroclimb/drivers/hardware_interface.h"

namespace ferroclimb {

/// Simulation parameters: time step, payload, sensor noise and the contact model. The defaults are
/// the ones docs/SIMULATION.md justifies; every value is checked by SimWorld (InputError).
struct SimConfig {
  /// Physics step; the joint PIDs and the EPM models run every step. The stiff pad contact needs
  /// ≤ 2 ms; 1 ms costs twice the computing time.
  double physics_dt_s = 0.002;
  /// Extra mass fixed to the body as a point mass (the published 7.5 kg payload runs).
  double payload_kg = 0.0;
  Eigen::Vector3d payload_position_base = Eigen::Vector3d(0.0, 0.0, 0.08);

  /// White Gaussian noise (standard deviations) on what read() reports; 0 = noise-free. Truth is
  /// never noisy.
  double imu_gyro_noise_rad_s = 0.0;
  double imu_accel_noise_m_s2 = 0.0;
  double imu_orientation_noise_rad = 0.0;  ///< small random rotation of the reported orientation
  double joint_position_noise_rad = 0.0;
  double joint_velocity_noise_rad_s = 0.0;
  double joint_torque_noise_Nm = 0.0;
  /// read() reports through the robot's own sensor model (RobotModel::sensors(), config
  /// `sensors:`): the IMU's white noise, its in-run bias (Gauss-Markov plus a random walk) and its
  /// turn-on bias; encoder counts; torque from current with its noise and per-joint gain error.
  /// Added to the white noise above. Off: the sensors are exact (unit tests of other parts).
  bool robot_sensors = false;
  std::uint64_t seed = 1;

  /// Period of the EPM drivers' status messages: read() reports each magnet's state as of its
  /// last status, with its age. < 0: MagnetParams::status_period_s (the real driver's 0.5 s);
  /// 0: the current state on every read.
  double magnet_status_period_s = -1.0;

  /// Gains of the posture reset() settles in and holds until the first write().
  double hold_kp_Nm_per_rad = 150.0;
  double hold_kd_Nm_s_per_rad = 3.0;
  /// Simulated time reset() lets the robot settle on its feet; the clock restarts at 0 after it.
  double settle_s = 1.0;

  /// Pad contact: direct stiffness and damping of MuJoCo's soft contact (solref = -k, -b), per unit
  /// of acceleration; stiff enough that 280 N of adhesion neither sinks the pad into the steel nor
  /// keeps friction from building up.
  double contact_stiffness = 50000.0;
  double contact_damping = 450.0;
  /// MuJoCo's ratio of frictional to normal constraint impedance (elliptic cones): with 1 a wall
  /// foot creeps ≈ 4 mm/s under its share of the weight, with 10 ≈ 0.4 mm/s, with 100 ≈ 0.04 mm/s,
  /// at no measurable extra cost.
  double friction_impratio = 100.0;
  /// Distance below which the magnet already pulls (MuJoCo margin and gap of the pad): the air gap
  /// the EPM bridges just before touch-down.
  double magnet_reach_m = 0.004;
  /// Magnet pad: a square plate of half side MagnetParams::pad_radius_m; its half thickness, the
  /// radius of its four contact spheres.
  double pad_half_thickness_m = 0.004;
  /// Rotor inertia reflected through the 18:1 gearbox (maxon DT 50 M rotor ≈ 1.1e-5 kg m² × 18²).
  double joint_armature_kg_m2 = 0.0035;
  /// The motors' voltage limit: at the full supply voltage a motor makes this torque at standstill
  /// (at the joint) and none at the no-load speed (ActuatorParams::max_speed_rad_s, 100 rpm at 24
  /// V), on a straight line between them, and brakes beyond it (back-EMF above the supply). The
  /// drive's current limit (ActuatorParams::peak_torque_Nm) cuts the line at 40 N·m. Assumed: twice
  /// the peak torque, so the full 40 N·m is there up to half the no-load speed
  /// (docs/SIMULATION.md).
  double motor_stall_torque_Nm = 80.0;
  /// Viscous damping of the passive ankle joints (the centring springs come from the robot model).
  double ankle_damping_Nm_s_per_rad = 0.01;
};

/// Ground truth of one foot, world frame.
struct FootTruth {
  Eigen::Vector3d p_world_foot = Eigen::Vector3d::Zero();   ///< magnet face centre
  Eigen::Vector3d p_world_ankle = Eigen::Vector3d::Zero();  ///< ankle centre (LegKinematics)
  /// The pad touches a scene solid (a contact at most 0.5 mm from touching or penetrating).
  bool in_contact = false;
  int solid_index = -1;  ///< Scene::solids index of the solid touched, -1 none
  /// Surface normal out of the steel at the contact (zero when not in contact).
  Eigen::Vector3d n_world = Eigen::Vector3d::Zero();
  /// Total force the surface exerts on the foot: contact forces plus the magnet's attraction, N.
  Eigen::Vector3d f_world_contact = Eigen::Vector3d::Zero();
  /// How hard the magnet is being pulled off: attraction minus the contact's normal push, ≥ 0, N;
  /// 0 while the pad does not touch (in_contact false: the magnet's pull across the air gap of a
  /// pad within reach pulls the foot towards the steel, nothing is being pulled off).
  double normal_pull_N = 0.0;
  double tangential_N = 0.0;  ///< shear magnitude at the contact, N
  /// Angle between the pad's face normal (face centre to ankle) and the contact normal, rad; NaN
  /// while no surface is within the magnet's reach.
  double pad_tilt_rad = std::numeric_limits<double>::quiet_NaN();
  /// What the magnet holds here now: normal_hold_N × EPM force fraction × material × condition, N.
  double adhesion_capacity_N = 0.0;
  MagnetState magnet_state = MagnetState::kOff;
  int pulses = 0;           ///< pulses fired in the current switch-on cycle
  int pulses_on_steel = 0;  ///< of those, the ones that completed with the face on steel
};

struct SimTruth {
  double time_s = 0.0;
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  Eigen::Vector3d v_world_base = Eigen::Vector3d::Zero();  ///< base origin velocity
  Eigen::Vector3d w_world_base = Eigen::Vector3d::Zero();  ///< body angular velocity, world axes
  std::array<FootTruth, kNumLegs> feet{};
  std::array<double, kNumJoints> q{}, dq{};
  std::array<double, kNumJoints> tau{};  ///< torque each motor applied in the last step, N·m
  /// What each joint's motor controller asked for in the last step, before the motor's limits:
  /// kp (q* − q) + kd (q̇* − q̇) + τ_ff from the last JointCommand, N·m.
  std::array<double, kNumJoints> tau_commanded{};
  /// The body, an actuator or a leg link (anything but a magnet pad) touches the structure.
  bool body_contact = false;
  /// The IMU's biases now (SimConfig::robot_sensors; zero otherwise), base axes.
  Eigen::Vector3d imu_gyro_bias_rad_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d imu_accel_bias_m_s2 = Eigen::Vector3d::Zero();
};

class SimWorld {
 public:
  /// Builds the MuJoCo model of `robot` on `scene`. InputError on a bad configuration or scene
  /// (naming the value or solid). The robot starts in the scene's first stance (reset()).
  SimWorld(const Scene& scene, const RobotModel& robot, const SimConfig& config = SimConfig());
  ~SimWorld();
  SimWorld(const SimWorld&) = delete;
  SimWorld& operator=(const SimWorld&) = delete;

  /// Places the robot at a stance: each leg's IK onto its foothold (stance.feet_world, or the
  /// nominal foot projected along -z_base onto the structure below the base), feet flat on the
  /// surface, magnets fully on, then lets it settle for SimConfig::settle_s holding that posture
  /// (SimConfig::hold_kp/kd) and restarts the clock at 0. InputError naming the stance and the leg
  /// when a foothold is off the structure or out of reach; the world is then left as it was.
  void reset(const SceneStance& stance);
  /// reset() to the scene stance of that name; InputError if there is none.
  void reset(const std::string& stance_name);

  /// The robot as the controller sees it: read()/write() like the real robot.
  HardwareInterface& hardware();

  /// Advances physics by duration_s (≥ 0): as many physics steps as bring the clock to the
  /// requested time (the remainder carries over to the next call). RunError if the physics
  /// diverges.
  void step(double duration_s);
  /// One physics step.
  void stepOnce();
  double time_s() const;
  double physicsDt_s() const;

  SimTruth truth() const;
  /// The robot has fallen off the structure (latched until the next reset()): no foot touches the
  /// structure, or the base is more than 0.5 m from the centroid of the feet that do, or anything
  /// but a magnet pad touches the structure.
  bool fell() const;
  /// Why fell() became true ("no foot in contact", …), empty while it is false.
  const std::string& fallReason() const;

  /// An external force on a foot, applied at its magnet face, held until changed (tests,
  /// disturbances). Zero removes it.
  void setFootForce(Leg leg, const Eigen::Vector3d& f_world_N);

  /// Places the robot kinematically, without physics or settling: base pose, joint angles
  /// ([3 * leg + j]), each foot's ankle turned so the face lies flat on a surface of normal
  /// n_world[leg] (as far as the ankle's ±tilt limits allow). Velocities zero. For checking the
  /// model against LegKinematics.
  void setConfiguration(const Eigen::Isometry3d& T_world_base,
                        const std::array<double, kNumJoints>& q,
                        const std::array<Eigen::Vector3d, kNumLegs>& n_world);

  /// Mass, centre of mass and inertia (about the CoM, base axes) of the whole MuJoCo robot in its
  /// current configuration, payload included: comparable with RobotModel::rigidBody().
  RigidBodyProperties rigidBody() const;

  /// The generated MJCF, for debugging (load it in MuJoCo's viewer).
  std::string modelXml() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferroclimb
