#pragma once
// BaseEkf: an error-state Kalman filter of the body's pose, velocity and IMU biases, with each
// stance foot a fixed point in the world (after Bloesch et al., "State Estimation for Legged
// Robots: Consistent Fusion of Leg Kinematics and IMU", RSS 2012, with its bias states).
//
// Nominal state: base position p and velocity v (world), orientation R = R_world_base (a unit
// quaternion), gyro and accelerometer biases b_g, b_a (base axes), and the world position of each
// foot's ankle p_f[leg]. Error state (27): δp, δv, δθ (local: R = R̂ Exp(δθ)), δb_g, δb_a,
// δp_f[4]. The IMU propagates it (the gyro's rate and the accelerometer's specific force, minus
// the biases); corrections come from what the legs and the magnets say:
//   - a fixed foot's ankle, measured by the leg's kinematics in the base frame:
//     z = fk(q) = Rᵀ (p_f − p) + noise (the encoders' resolution through the leg Jacobian, and
//     the kinematic model's error);
//   - a foot whose magnet holds is a zero-velocity point: 0 = v + R (ω × fk(q) + J q̇);
//   - the surface a held foot stands on (its plane in the map the plan was made on): the ankle lies
//     one foot length above the plane (the pad flat). With three feet held this bounds the drift
//     along the surface normal and the tilt against the surface, which the IMU and the legs alone
//     cannot.
// A foot's measurements are refused while its distance to every other fixed foot (measured by
// the legs alone) has changed since they were fixed — a pad tipping over its edge or sliding —,
// when their innovation fails the gate (Mahalanobis distance, chi-square with 3 degrees of
// freedom), and while the contact force its joint torques give lies outside what its magnet and
// friction hold; a foot refused for a while has slipped: it is re-anchored
// where it is now and the slip counted. Yaw about gravity (and position along the surface) are not
// observable: they drift, and the drift is reported by whoever knows the truth.

#include <Eigen/Geometry>
#include <array>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/drivers/hardware_interface.h"

namespace ferroclimb {

struct BaseEkfConfig {
  /// IMU noise, continuous-time densities (BaseEkfConfig::fromRobot: the robot's IMU, ×
  /// imu_noise_inflation for what a first-order propagation leaves out).
  double gyro_noise_density = 0.0;       ///< rad/s/√Hz
  double accel_noise_density = 0.0;      ///< m/s²/√Hz
  double gyro_bias_walk_density = 0.0;   ///< rad/s²/√Hz
  double accel_bias_walk_density = 0.0;  ///< m/s³/√Hz
  double gyro_bias_prior_rad_s = 0.0;    ///< 1 σ of the bias at start (turn-on + in-run)
  double accel_bias_prior_m_s2 = 0.0;
  /// Encoder noise at the joint (the resolution's uniform error, 1 σ) and the kinematic model's
  /// error at the ankle per axis (link flex, calibration, a pad rocking on its edge). m, rad.
  double encoder_noise_rad = 0.0;
  double encoder_velocity_noise_rad_s = 0.0;
  double kinematics_noise_m = 0.004;
  /// A fixed foot's ankle creeps with this density (a pad settles, rocks, creeps in shear), m/√s.
  double foot_creep_density = 0.002;
  /// A held foot's velocity beyond what its kinematics give (the pad rocking), 1 σ per axis.
  double foot_velocity_noise_m_s = 0.02;
  /// The map's plane under a held foot, along its normal (the map's error), m.
  double surface_noise_m = 0.003;
  /// Whether the planes of the feet's surfaces are used (off: the IMU and the legs alone).
  bool use_surfaces = true;
  /// Start: the pose from the known start footholds, with these uncertainties (1 σ per axis).
  double initial_position_sigma_m = 0.003;
  double initial_orientation_sigma_rad = 0.01;
  double initial_velocity_sigma_m_s = 0.02;
  double initial_foot_sigma_m = 0.002;
  /// Gate: chi-square with 3 dof at p = 0.999.
  double gate_chi2 = 16.27;
  /// Fixed ankles keep their distances to each other within this (a pad rocking a little on the
  /// steel, the legs' kinematic error); a foot whose distance to every other fixed foot changed by
  /// more is moving and is refused.
  double rigidity_tolerance_m = 0.006;
  /// A foot's plane is used only while its kinematics agree with the estimate this well (NIS,
  /// chi-square with 3 dof at p = 0.95).
  double surface_consistency_chi2 = 7.81;
  /// A foot refused this long in a row (by the gate or its force) has slipped.
  double slip_after_s = 0.1;
  /// The torque check: a foot holds while its tangential force is at most
  /// force_check_margin × friction × (EkfFoot::hold_N + push) and its pull at most
  /// force_check_margin × EkfFoot::hold_N. ≤ 0: the check is off.
  double force_check_margin = 1.0;

  /// The robot's sensors (RobotModel::sensors()), with the IMU's white noise inflated by this.
  static BaseEkfConfig fromRobot(const RobotModel& robot, double imu_noise_inflation = 2.0);
};

/// What the controller knows of each foot this tick.
struct EkfFoot {
  bool fixed = false;      ///< in stance and settled: a fixed point of the world
  bool magnet_on = false;  ///< its magnet holds (switched on, at full force): a zero-velocity foot
  double hold_N = 0.0;     ///< the pull its magnet holds now (the torque check's capacity)
  /// The plane the foot stands on (the plan's foothold: its face point and normal), if known.
  bool surface_known = false;
  Eigen::Vector3d p_world_face = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();
};

/// A plane the camera sees, matched to a plane of the map: in the camera's optical frame (the
/// robot's T_base_camera) n_camera · x + d_camera = 0, in the world n_world · x + d_world = 0,
/// both normals unit and pointing to the same side. The perceived plane's uncertainty: its
/// normal's angle and its offset, 1 σ.
struct PlaneObservation {
  Eigen::Vector3d n_camera = Eigen::Vector3d::UnitZ();
  double d_camera = 0.0;
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();
  double d_world = 0.0;
  double sigma_normal_rad = 0.01;
  double sigma_offset_m = 0.005;
};

struct BaseEkfStats {
  std::array<int, kNumLegs> rejected_updates{};  ///< foot updates refused by the gate
  std::array<int, kNumLegs> force_refusals{};    ///< ... by the torque check
  std::array<int, kNumLegs> moving_refusals{};   ///< ... by the fixed feet's rigidity
  std::array<int, kNumLegs> slips{};             ///< feet re-anchored after refusals
  int planes_used = 0;                           ///< camera planes corrected with
  int planes_refused = 0;                        ///< ... and refused by the gate
};

class BaseEkf {
 public:
  static constexpr int kDim = 27;
  using Matrix = Eigen::Matrix<double, kDim, kDim>;
  using Vector = Eigen::Matrix<double, kDim, 1>;
  /// Error-state blocks.
  static constexpr int kP = 0, kV = 3, kTheta = 6, kBg = 9, kBa = 12, kFeet = 15;

  BaseEkf(const RobotModel& robot, const BaseEkfConfig& config,
          const Eigen::Vector3d& gravity_world);

  /// Starts at rest on four feet whose ankles stand at known world positions (the plan's start
  /// stance): the pose that best fits the legs' kinematics to them (least squares), zero velocity,
  /// zero biases with their priors.
  void reset(const RobotMeasurement& m,
             const std::array<Eigen::Vector3d, kNumLegs>& p_world_ankles);
  /// One tick: propagates with the IMU over the time since the last measurement, then corrects
  /// with the feet. Returns false if the measurement is not newer than the last.
  bool update(const RobotMeasurement& m, const std::array<EkfFoot, kNumLegs>& feet);
  /// Corrects with a plane the camera sees (the surface the feet hold, the surface ahead),
  /// matched to the map: it bounds the drift along that plane's normal and the tilt against it.
  /// Gated (chi-square, 3 dof, BaseEkfConfig::gate_chi2); returns whether it was used.
  bool updatePlane(const PlaneObservation& plane);
  /// A foot becomes a fixed point where the estimate and its kinematics put it now (its
  /// uncertainty follows from the body's and the kinematics'), standing on its plane (a touchdown).
  void anchor(Leg leg, const RobotMeasurement& m);

  const Eigen::Vector3d& position() const { return p_; }
  const Eigen::Vector3d& velocity() const { return v_; }
  const Eigen::Quaterniond& orientation() const { return q_; }
  Eigen::Isometry3d pose() const;
  /// The body rate (base axes): the gyro's minus its bias.
  const Eigen::Vector3d& angularVelocity() const { return w_; }
  const Eigen::Vector3d& gyroBias() const { return bg_; }
  const Eigen::Vector3d& accelBias() const { return ba_; }
  const Eigen::Vector3d& footPosition(Leg leg) const { return pf_[index(leg)]; }
  const Matrix& covariance() const { return P_; }
  const BaseEkfStats& stats() const { return stats_; }
  /// The foot was refused this tick (gate or force), or re-anchored after a slip.
  bool refused(Leg leg) const { return refused_now_[index(leg)]; }

 private:
  void propagate(const ImuMeasurement& imu, double dt);
  /// A measurement's Jacobian (rows × 27), nonzero in at most three of the error state's 3-column
  /// blocks: each block's first column and its rows × 3 entries.
  template <int Rows>
  struct Jacobian {
    std::array<int, 3> col{};
    std::array<Eigen::Matrix<double, Rows, 3>, 3> block;
    int blocks = 0;
    void add(int first_col, const Eigen::Matrix<double, Rows, 3>& h) {
      col[blocks] = first_col;
      block[blocks++] = h;
    }
  };
  /// Standard EKF correction with a measurement of `rows` rows: residual y, Jacobian H, noise Rm.
  /// Returns the NIS; applies it only if `gate` <= 0 or NIS <= gate. P stays symmetric to
  /// rounding; update() symmetrises it once per tick.
  template <int Rows>
  double correct(const Eigen::Matrix<double, Rows, 1>& y, const Jacobian<Rows>& H,
                 const Eigen::Matrix<double, Rows, Rows>& Rm, double gate);
  void inject(const Vector& dx);
  bool forceHolds(Leg leg, const RobotMeasurement& m, const EkfFoot& foot) const;

  const RobotModel* robot_;
  BaseEkfConfig config_;
  Eigen::Vector3d g_world_;
  Eigen::Vector3d p_ = Eigen::Vector3d::Zero(), v_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d bg_ = Eigen::Vector3d::Zero(), ba_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_ = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, kNumLegs> pf_{};
  Matrix P_ = Matrix::Identity();
  double t_ = 0.0;
  bool started_ = false;
  std::array<double, kNumLegs> refused_since_{};
  /// Distance between two fixed ankles when both became fixed (NaN: not both fixed).
  std::array<std::array<double, kNumLegs>, kNumLegs> pair_distance_{};
  /// The foot stands on its pad on its plane (false after it slipped, until it is anchored anew).
  std::array<bool, kNumLegs> on_plane_{};
  std::array<bool, kNumLegs> refused_now_{};
  BaseEkfStats stats_;
};

}  // namespace ferroclimb
