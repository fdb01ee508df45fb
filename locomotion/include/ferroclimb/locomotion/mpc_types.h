#pragma once
// Value types of the model predictive controller (mpc.h): its configuration, the reference it
// tracks, the state it starts from and the solution it returns. See docs/MPC.md for the
// formulation.

#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "ferroclimb/core/legs.h"

namespace ferroclimb {

/// How the MPC computes derivatives and solves each iteration. The default is the fast one; the
/// others exist to measure it against (bench/src/mpc_bench.cpp) and to check it (tests).
enum class MpcBackend {
  /// Hand-written Jacobians, Gauss-Newton step by a Riccati-style block elimination (inputs
  /// first, then a block-tridiagonal Cholesky over the states) with a backtracking line search.
  /// Allocation-free after construction.
  kStructuredAnalytic,
  /// The same step with Ceres autodiff of the same residuals.
  kStructuredAutoDiff,
  /// ceres::Solve on the same problem, analytic Jacobians, SPARSE_SCHUR with the inputs
  /// eliminated first and options that skip checks and re-evaluation.
  kCeresTunedAnalytic,
  /// The naive formulation: ceres::Solve, autodiff of the same costs, Ceres' default options.
  kCeresNaiveAutoDiff,
};
const char* toString(MpcBackend backend);

/// Weights of the cost: cost = ½ Σ_k dt_k Σ w·e², barriers included (they are zero when their
/// inequality holds with its margin). Units: per m², rad², (m/s)², (rad/s)², N², (rad/s)², ...
struct MpcWeights {
  double base_position = 1.0e5;
  double base_orientation = 5.0e4;  ///< on the quaternion error 2·vec(q ⊗ q_ref⁻¹), ≈ angle²
  double base_velocity = 1.0e3;
  double base_angular_velocity = 5.0e2;
  double joint_position = 2.0e1;
  /// Deviation from the target spreading the weight over the stances (1e-3 until 2026-12-23:
  /// feet squeezed against each other with internal forces; docs/MPC.md).
  double contact_force = 1.0e-2;
  double joint_velocity = 2.0;
  double stance_foot = 1.0e7;    ///< stance ankle off its foothold
  double swing_foot = 1.0e5;     ///< swing ankle off its trajectory
  double swing_force = 1.0e3;    ///< any force on a swing foot
  double terminal_factor = 5.0;  ///< terminal state weights = factor × stage weights (× 1 s)
  /// Dynamics defects are penalties (multiple shooting in least squares); they are not scaled
  /// with dt.
  double dynamics_position = 1.0e10;
  double dynamics_orientation = 1.0e10;
  double dynamics_velocity = 1.0e8;
  double dynamics_angular_velocity = 1.0e6;
  double dynamics_joint = 1.0e10;
};

/// Relaxed barriers: quadratic in the violation of (inequality − margin), zero inside.
struct MpcBarriers {
  double force_weight = 1.0e3;        ///< friction cone, pull, touchdown force, per N²
  double force_margin_N = 2.0;        ///< kept from the cone, pull and touchdown bounds
  double friction_smoothing_N = 1.0;  ///< ε in sqrt(|f_t|² + ε²)
  double torque_weight = 1.0e3;       ///< per (N·m)²
  double torque_margin_Nm = 2.0;
  double joint_speed_weight = 1.0e4;  ///< per (rad/s)²
  double joint_speed_margin_rad_s = 0.5;
  double joint_position_weight = 1.0e5;  ///< per rad²
  double joint_position_margin_rad = 0.05;
};

struct MpcConfig {
  double horizon_s = 1.0;
  double dt_s = 0.02;  ///< knot spacing up to near_horizon_s
  /// Knots beyond near_horizon_s are far_dt_s apart (the last interval ends at horizon_s). With
  /// near_horizon_s >= horizon_s the grid is uniform.
  double near_horizon_s = 1.0;
  double far_dt_s = 0.05;
  /// Real-time iteration: Gauss-Newton steps per tick. Two: one step lags at contact switches
  /// (docs/MPC.md), and in closed loop on the simulated wall with a 7.5 kg payload the lag let the
  /// plan drift until solves failed; the second step costs ~1.7 ms.
  int max_iterations = 2;
  /// A solution the acceptance test below refuses after max_iterations steps takes further steps,
  /// up to this many in all (within time_limit_s; none when it is not above max_iterations), until
  /// it passes; then, if it iterated from the warm start, the same from the reference.
  int max_iterations_to_accept = 4;
  double time_limit_s = 0.012;  ///< a solve that takes longer is reported late (kTimeLimit)
  /// Time between two solve() calls, used to shift the previous solution as warm start when the
  /// caller does not say (solve's elapsed_s < 0).
  double tick_period_s = 0.01;
  /// Payload carried by the base: its mass at a base-frame point (added to the composite body).
  double payload_kg = 0.0;
  Eigen::Vector3d payload_position_base{0.0, 0.0, 0.08};
  double min_touchdown_force_N = 20.0;
  /// A solution whose knot-0 stance ankle error or dynamics defect exceeds these is treated as a
  /// failed solve (e.g. a reference the robot cannot follow).
  double max_accepted_foot_error_m = 0.05;
  double max_accepted_defect = 0.5;
  /// Only the dynamics defects of intervals starting within this time of now are checked against
  /// max_accepted_defect (the first interval always is): the outputs come from the first knots, and
  /// a far part of the horizon that one real-time iteration has not yet made consistent (a
  /// demanding lift-off a second ahead) is improved by the ticks to come.
  double defect_check_horizon_s = 0.2;
  /// Each solve iterates from the cheaper of the shifted previous solution and the reference
  /// (both from the measured state); MpcSolution::restarted says when it was the reference.
  bool restart_from_reference = true;
  MpcWeights weights;
  MpcBarriers barriers;
  MpcBackend backend = MpcBackend::kStructuredAnalytic;
  /// Added to the Gauss-Newton diagonal (Levenberg). It shapes the steps, not the optimum. It is
  /// about five times the contact-force weight × dt, so it governs the force directions the cost
  /// barely sees: how the weight is shared between the stance feet. At 1e-6 (until 2026-12-24)
  /// the two steps per tick left those unconverged, and consecutive solves on a wall-to-ceiling
  /// corner moved the stance torques by up to 16 N·m (p99 of the 2 ms changes, against 0.8 now):
  /// pads rocked at 100 Hz until one tipped (docs/MPC.md, "Damping"); 1e-4 still let them (p99
  /// 11 N·m), 3e-4 did not. 1e-3 keeps a margin from that edge; the price is a cost gap to the
  /// converged solve of up to 0.3 (ground) and 2.8 (ceiling) at steps, with the same tracking.
  double levenberg_damping = 1.0e-3;
};

/// Reference of one leg at one knot.
struct MpcLegReference {
  bool stance = true;
  /// Magnet face centre: the foothold in stance, the swing trajectory's point in swing. The ankle
  /// centre the MPC constrains sits foot_length_m above it along n_world.
  Eigen::Vector3d p_world_foot = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world_foot = Eigen::Vector3d::Zero();  ///< informative (the MPC tracks p)
  Eigen::Vector3d n_world = Eigen::Vector3d::UnitZ();      ///< surface normal, out of the steel
  /// Normal pull the caller allows: capacity × quality ÷ safety factor; 0 on non-steel.
  double adhesion_N = 0.0;
  /// What the magnet holds there (capacity × quality): it shifts the friction cone,
  /// μ (f_n + holding_N) ≥ |f_t|, while the pull stays within adhesion_N (the rule of the
  /// controller's support check). The cone never takes less than adhesion_N: a reference that sets
  /// only adhesion_N keeps the cone as conservative as the pull.
  double holding_N = 0.0;
  double friction_coefficient = 160.0 / 280.0;
  /// The EPM is still magnetising after touchdown: the foot must push with at least
  /// MpcConfig::min_touchdown_force_N.
  bool recent_touchdown = false;
};

/// The reference at one knot time.
struct MpcKnot {
  Eigen::Vector3d p_world_base = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_world_base = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_world_base = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_base = Eigen::Vector3d::Zero();  ///< angular velocity, base axes
  /// Joint reference, leg-major [3 * leg + j] (from IK of the reference feet).
  std::array<double, kNumJoints> q_joints{};
  std::array<MpcLegReference, kNumLegs> legs{};
  Eigen::Vector3d gravity_world{0.0, 0.0, -9.81};
};

struct MpcState {
  Eigen::Vector3d p_world_base = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_world_base = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_world_base = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_base = Eigen::Vector3d::Zero();
  std::array<double, kNumJoints> q_joints{};
};

enum class MpcStatus {
  kSolved,              ///< converged (a step below tolerance) within max_iterations
  kIterationLimit,      ///< max_iterations steps taken (the normal real-time outcome)
  kTimeLimit,           ///< the solve was late: outputs come from the previous solution, shifted
  kFailedUsedPrevious,  ///< the solve failed: outputs come from the previous solution, shifted
  kFailedNoPrevious,    ///< the solve failed and there is none: outputs hold the reference
};
const char* toString(MpcStatus status);
/// True if the outputs come from this tick's solve.
inline bool isFresh(MpcStatus status) {
  return status == MpcStatus::kSolved || status == MpcStatus::kIterationLimit;
}

/// How far the returned trajectory is from satisfying the constraints (worst over all knots).
struct MpcViolation {
  double dynamics_defect = 0.0;      ///< largest tangent-space defect (m, rad, m/s, rad/s)
  double stance_foot_error_m = 0.0;  ///< stance ankle off its foothold
  double swing_foot_error_m = 0.0;   ///< swing ankle off its trajectory
  double swing_force_N = 0.0;
  double friction_cone_N = 0.0;     ///< max(0, |f_t| − μ(f_n + F_hold))
  double pull_N = 0.0;              ///< max(0, −f_n − F_mag)
  double touchdown_force_N = 0.0;   ///< max(0, F_min − f_n) on touchdown knots
  double joint_torque_Nm = 0.0;     ///< beyond the torque limit
  double joint_speed_rad_s = 0.0;   ///< beyond the speed limit
  double joint_position_rad = 0.0;  ///< beyond the joint range
};

struct MpcSolution {
  MpcStatus status = MpcStatus::kFailedNoPrevious;
  /// Contact force on each foot from the environment, world frame, at knot 0.
  std::array<Eigen::Vector3d, kNumLegs> f_world_foot{};
  /// Feed-forward joint torques for those forces: τ = Jᵀ(−f) (the foot exerts −f), N·m.
  std::array<double, kNumJoints> tau_joints{};
  std::array<double, kNumJoints> dq_joints{};      ///< joint velocity at knot 0, rad/s
  std::array<double, kNumJoints> q_joints_next{};  ///< joint positions predicted at knot 1
  std::vector<MpcState> predicted;                 ///< the state at every knot
  double solve_time_ms = 0.0;
  double cost = 0.0;          ///< after the solve (of the returned trajectory)
  double initial_cost = 0.0;  ///< of the warm start
  int iterations = 0;
  /// The solve iterated from the reference, not from the previous solution, which cost more
  /// (MpcConfig::restart_from_reference).
  bool restarted = false;
  MpcViolation violation;
};

}  // namespace ferroclimb
