#pragma once
// The robot model: every number of the reference robot (docs/ROBOT.md), loaded strictly from
// config/magnecko.yaml, with the leg kinematics, the adhesion model of the EPM feet and the
// composite rigid body at the default stance.

#include <Eigen/Geometry>
#include <array>
#include <map>
#include <string>

#include "ferroclimb/core/leg_kinematics.h"
#include "ferroclimb/core/legs.h"
#include "ferroclimb/core/surface.h"

namespace ferroclimb {

/// Electro-permanent-magnet foot (OpenGrab EPM v3 with a friction ring).
struct MagnetParams {
  double switch_on_s = 0.18;
  double switch_off_s = 0.35;
  int pulses_for_full_force = 2;
  /// A foot that has just landed is pressed this hard along its normal while its magnet switches
  /// on (the controller's touchdown bound): until then it holds by friction alone, and the other
  /// feet carry the press's moment.
  double touchdown_press_N = 20.0;
  double max_adhesion_N = 380.0;  ///< on flat S235JR steel, bare magnet
  double normal_hold_N = 280.0;   ///< with the friction ring: normal pull the foot holds
  double lateral_hold_N = 160.0;  ///< with the friction ring: shear the foot holds at normal_hold_N
  /// Radius of the magnet face with its friction ring: a foothold holds as well as the surface
  /// under the whole pad (docs/PLANNER.md, "Adhesion under the pad").
  double pad_radius_m = 0.03;
  /// How far a pad may hang over the edge of the face it stands on: the planner and the checker
  /// keep its centre at least pad_radius_m - pad_overhang_m from every edge where the face
  /// drops away (a pad across a bar narrower than itself rolls off it).
  double pad_overhang_m = 0.01;
  double status_period_s = 0.5;
  int dronecan_command_id = 1070;
  int dronecan_status_id = 1071;
  /// Friction coefficient of the foot's ring on steel: lateral_hold_N / normal_hold_N.
  double friction_coefficient() const { return lateral_hold_N / normal_hold_N; }
};

/// How well the magnet holds on a surface: a factor 0..1 of normal_hold_N per material and per
/// condition, and the fall of EPM force with air gap (from roughness) and with the foot's tilt
/// relative to the surface.
struct AdhesionModel {
  std::map<Material, double> material_factor;
  std::map<Condition, double> condition_factor;
  /// Force falls as exp(-gap / gap_decay_m) with the mean air gap between magnet face and steel.
  double gap_decay_m = 0.0005;
  /// Residual tilt of the foot face on the patch (from non-flatness) reduces contact:
  /// cos(tilt)^tilt_exponent.
  double tilt_exponent = 4.0;
  /// The magnet pad's radius (MagnetParams::pad_radius_m, copied by RobotModel::load), for code
  /// that rates a foothold by the surface under the whole pad from the adhesion model alone
  /// (SurfaceMap::fromScene).
  double pad_radius_m = 0.03;

  /// Factor for a clean, flat patch of `material`, optionally with a `condition` on it.
  double factor(Material material, const Condition* condition = nullptr) const;
  /// Factor for a patch with measured roughness (RMS of residuals, m) and residual tilt (rad), on
  /// top of factor().
  double patchFactor(double material_condition_factor, double roughness_rms_m,
                     double tilt_rad) const;
};

struct ActuatorParams {
  double peak_torque_Nm = 40.0;
  double max_speed_rad_s = 100.0 * 2.0 * 3.14159265358979323846 / 60.0;
  double gear_ratio = 18.0;
  double mass_kg = 0.51;
  double diameter_m = 0.074;
  double length_m = 0.055;
};

/// The body IMU (config `sensors.imu`): white noise, a bias that wanders in-run, a bias at turn-on.
/// The simulation's IMU model and the state estimator's noise model. SI units.
struct ImuParams {
  double rate_hz = 800.0;  ///< the IMU's sample rate; the driver integrates samples per tick
  double gyro_noise_density_rad_s_sqrt_hz = 0.0;      ///< angular random walk
  double gyro_bias_instability_rad_s = 0.0;           ///< in-run (Allan minimum)
  double gyro_bias_random_walk_rad_s2_sqrt_hz = 0.0;  ///< rate random walk
  double gyro_turn_on_bias_rad_s = 0.0;               ///< 1 sigma per axis, fixed in a run
  double accel_noise_density_m_s2_sqrt_hz = 0.0;      ///< velocity random walk
  double accel_bias_instability_m_s2 = 0.0;
  double accel_bias_random_walk_m_s3_sqrt_hz = 0.0;
  double accel_turn_on_bias_m_s2 = 0.0;
  /// Correlation time of the in-run bias (a first-order Gauss-Markov process of standard
  /// deviation *_bias_instability).
  double bias_correlation_time_s = 100.0;
  /// Continuous-time density of a random walk that has the in-run bias's spread after one
  /// correlation time plus the rate random walk: what an estimator's random-walk bias state needs.
  double gyroBiasWalkDensity() const;
  double accelBiasWalkDensity() const;
};

/// Joint sensing (config `sensors.encoders`, `sensors.joint_torque`).
struct JointSensingParams {
  double position_resolution_rad = 0.0;  ///< one encoder count at the joint
  double velocity_noise_rad_s = 0.0;     ///< the drive's velocity estimate, white, 1 sigma
  /// Torque from phase current: white noise, and a per-joint gain error (torque constant,
  /// gearbox efficiency), 1 sigma, fixed in a run.
  double torque_noise_Nm = 0.0;
  double torque_gain_error = 0.0;
};

struct SensorParams {
  ImuParams imu;
  JointSensingParams joints;
};

/// Mass properties of the single rigid body used by the MPC, at a given stance.
struct RigidBodyProperties {
  double mass_kg = 0.0;
  Eigen::Vector3d com_base = Eigen::Vector3d::Zero();          ///< centre of mass in the base frame
  Eigen::Matrix3d inertia_com_base = Eigen::Matrix3d::Zero();  ///< about the CoM, base axes
};

class RobotModel {
 public:
  /// Loads config/magnecko.yaml (or any file of that format). Throws InputError on any problem.
  static RobotModel load(const std::string& path);

  const std::string& name() const { return name_; }
  const LegKinematics& leg(Leg leg) const { return legs_[index(leg)]; }
  const LegGeometry& legGeometry() const { return leg_geometry_; }
  const MagnetParams& magnet() const { return magnet_; }
  const AdhesionModel& adhesion() const { return adhesion_; }
  const ActuatorParams& actuator() const { return actuator_; }
  const SensorParams& sensors() const { return sensors_; }

  /// The shear a standing pad takes per newton pressing it (its magnet's pull included): the
  /// magnet's lateral / normal hold, or less where the pad tips over its edge first — the shear
  /// at the passive ankle, foot_length_m above the face, moves the centre of pressure off the pad
  /// once |f_t| L > r (f_n + F_mag). One number for the planner's statics, the controller's
  /// release check and the MPC's cones (the simulator's contacts use the magnet's friction and
  /// tip the pad by themselves).
  double stanceFrictionCoefficient() const;

  /// How far from its ankle centre a foot's pad reaches in any orientation on the passive ankle:
  /// √(L² + 2r²), the corners of the square pad (half side r = magnet().pad_radius_m, the face
  /// foot_length_m L from the ankle). In the air the ankle's springs let the pad swing 10-35° off
  /// its tibia (docs/LOCOMOTION.md), so near another surface (the other face of a concave corner)
  /// only this much room keeps the pad off it whatever its tilt at touchdown; with less, pads
  /// touched the wall first, stood on their edge and rolled over until a tibia hit.
  double padReach_m() const;
  /// Structure less than this above a foothold's plane is the landing surface itself (its
  /// unevenness, a map's 2 cm cells), not room taken from the pad (RobotModel::padReach_m).
  static constexpr double kPadRoomFloor_m = 0.02;

  double totalMass_kg() const;
  double bodyMass_kg() const { return body_mass_kg_; }
  const Eigen::Vector3d& bodySize_m() const { return body_size_m_; }
  /// Height of the base origin (the plane of the hip joints) above the surface at the nominal
  /// stance.
  double nominalHeight_m() const { return nominal_height_m_; }
  /// Nominal foot contact points in the base frame, on the surface plane z = -nominalHeight_m().
  std::array<Eigen::Vector3d, kNumLegs> nominalFeet_base() const;
  /// Joint angles of the nominal stance on a flat surface (insect posture), [leg][joint].
  std::array<Eigen::Vector3d, kNumLegs> nominalJoints() const;

  /// Composite mass, CoM and inertia of body, legs and feet with the legs at `q` ([leg] = hip yaw,
  /// hip pitch, knee) and every foot's axis along `n_base` (the surface normal in the base frame).
  RigidBodyProperties rigidBody(const std::array<Eigen::Vector3d, kNumLegs>& q,
                                const Eigen::Vector3d& n_base = Eigen::Vector3d::UnitZ()) const;
  /// Joint torques that hold leg `leg` at `q` against gravity `g_base` (base axes) when its foot
  /// is free: τ = −Σ m_i J_iᵀ g over the leg's moving masses (actuators, links, foot). N·m.
  Eigen::Vector3d legGravityTorques(Leg leg, const Eigen::Vector3d& q,
                                    const Eigen::Vector3d& g_base) const;
  /// rigidBody() at the nominal stance.
  RigidBodyProperties rigidBodyAtNominalStance() const;

  /// Mounting pose of the front depth camera (optical frame) on the body.
  const Eigen::Isometry3d& T_base_camera() const { return T_base_camera_; }
  /// Camera configuration file named by the robot configuration, resolved relative to it.
  const std::string& cameraConfigPath() const { return camera_config_path_; }

 private:
  std::string name_;
  LegGeometry leg_geometry_;
  std::array<LegKinematics, kNumLegs> legs_;
  MagnetParams magnet_;
  AdhesionModel adhesion_;
  ActuatorParams actuator_;
  SensorParams sensors_;
  double body_mass_kg_ = 0.0;
  Eigen::Vector3d body_size_m_ = Eigen::Vector3d::Zero();
  double leg_link_mass_kg_ = 0.0;
  double foot_mass_kg_ = 0.0;
  double nominal_height_m_ = 0.0;
  Eigen::Vector2d nominal_stance_m_ = Eigen::Vector2d::Zero();
  Eigen::Isometry3d T_base_camera_ = Eigen::Isometry3d::Identity();
  std::string camera_config_path_;
};

}  // namespace ferroclimb
